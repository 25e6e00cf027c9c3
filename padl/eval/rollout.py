"""Skill-policy rollouts for the paper's measurements: N environments, each with its own start
state and latent z, stepped for a fixed number of control steps without resets (a character
that falls stays down: its states count as they are)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.character.observation import observation_indices, observe_state
from padl.character.rotations import heading_angle
from padl.env.actions import action_to_pd_targets, make_action_mapping
from padl.errors import PadlError
from padl.rl.normalizer import RunningNormalizer
from padl.rl.policy import LoadedPolicy, load_policy
from padl.sim import SimConfig, make_simulator

CONTROL_STEPS = 300  # 10 s at 30 Hz


@dataclass
class Rollout:
    """What a rollout recorded, step 0 = the start state: char_obs (T+1, N, 140) the character
    observations (raw), root_pos (T+1, N, 3), root_vel (T+1, N, 3), heading (T+1, N, 2) the
    unit ground direction the pelvis faces, qpos (T+1, N, 38) the character's joint positions
    (root position, root quaternion, 31 hinge angles)."""

    char_obs: Tensor
    root_pos: Tensor
    root_vel: Tensor
    heading: Tensor
    qpos: Tensor


def load_skill_policy(checkpoint: Path, device: torch.device | str = "cpu") -> LoadedPolicy:
    loaded = load_policy(checkpoint, device)
    if loaded.task != "skill":
        raise PadlError(f"{checkpoint}: a {loaded.task} policy; these measurements take a skill policy")
    return loaded


def feature_normalizer(loaded: LoadedPolicy, size: int) -> RunningNormalizer:
    """The normaliser of the discriminator's character-state features (its own where the
    checkpoint holds it; a slim export's policy normaliser restricted to those features else)."""
    if loaded.disc_norm is not None:
        return loaded.disc_norm.cpu()
    norm = RunningNormalizer(size)
    norm.load_state_dict({"mean": loaded.obs_norm.mean[:size].cpu(), "var": loaded.obs_norm.var[:size].cpu(),
                          "count": loaded.obs_norm.count.cpu()})
    return norm


@torch.no_grad()
def roll_out(loaded: LoadedPolicy, qpos: Tensor, qvel: Tensor, latents: Tensor, steps: int = CONTROL_STEPS,
             sample: Tensor | None = None, seed: int = 0, backend: str = "mujoco_cpu") -> Rollout:
    """Start N environments at qpos (N,38) / qvel (N,37), condition environment i on latents[i]
    (N, D), and step them `steps` control steps with the policy's mean action, or, where
    `sample` (N,) bool is set, an action drawn from the policy (seeded by `seed`)."""
    n = len(qpos)
    want = loaded.obs_norm.mean.numel()
    with make_simulator(SimConfig(backend=backend, num_envs=n, threads=0)) as sim:
        idx = observation_indices(sim.layout)
        mapping = make_action_mapping(sim.layout, loaded.action_offset)
        sim.reset(torch.arange(n), qpos.double(), qvel.double())
        gen = torch.Generator().manual_seed(seed)
        sample = torch.zeros(n, dtype=torch.bool) if sample is None else sample
        records: dict[str, list[Tensor]] = {"char_obs": [], "root_pos": [], "root_vel": [], "heading": [], "qpos": []}

        def record(state) -> Tensor:
            char = observe_state(state, idx).float()
            records["char_obs"].append(char)
            records["root_pos"].append(state.root_pos.float().clone())
            records["root_vel"].append(state.root_lin_vel.float().clone())
            yaw = heading_angle(state.root_quat.float())
            records["heading"].append(torch.stack((torch.cos(yaw), torch.sin(yaw)), dim=-1))
            records["qpos"].append(state.character_qpos().float().clone())
            return char

        char = record(sim.get_state())
        if char.shape[1] + latents.shape[1] != want:
            raise PadlError(f"the policy takes {want - char.shape[1]}-D latents, the skill space gives "
                            f"{latents.shape[1]}: give the embedding the policy was trained with (--embedding)")
        for _ in range(steps):
            obs = torch.cat((char, latents.float()), dim=1)
            dist = loaded.policy.distribution(loaded.obs_norm(obs.to(loaded.device)))
            action = dist.mean.cpu()
            if sample.any():
                noise = torch.randn(action.shape, generator=gen) * dist.stddev.cpu()
                action = torch.where(sample[:, None], action + noise, action)
            sim.step(action_to_pd_targets(action, mapping))
            char = record(sim.get_state())
    return Rollout(**{k: torch.stack(v) for k, v in records.items()})


def standing_starts(n: int) -> tuple[Tensor, Tensor]:
    """n characters standing still at the origin in the default pose."""
    qpos = torch.as_tensor(default_qpos(), dtype=torch.float64).expand(n, QPOS_SIZE).clone()
    return qpos, torch.zeros(n, QPOS_SIZE - 1, dtype=torch.float64)


def clip_first_frames(library, clips: Tensor) -> tuple[Tensor, Tensor]:
    """The reference states at each clip's first frame (N,), lifted as reference-state
    initialisation lifts them so no body starts inside the floor."""
    state = library.state(clips, torch.zeros(len(clips), dtype=torch.float64))
    state.qpos[:, 2] += library.frame_depth[library.start[clips]]
    return state.qpos, state.qvel

