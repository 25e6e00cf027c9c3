"""Skill interpolation: the policy conditioned on slerp(z_from, z_to, t) for t in [0, 1].

Per t, from standing starts, `episodes` episodes of 300 control steps (episode 0 the policy's
mean action, the others actions drawn from it): the mean forward speed (the pelvis's ground
velocity along the direction it faces, m/s), the mean pelvis height (m), and the fall rate
(the share of episodes whose pelvis went below 0.3 m, the environments' fall height)."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import Tensor

from padl.embedding.space import SkillSpace
from padl.env.task_env import EnvConfig
from padl.errors import PadlError
from padl.eval.rollout import CONTROL_STEPS, load_skill_policy, roll_out, standing_starts


def slerp(a: Tensor, b: Tensor, t: float) -> Tensor:
    """Spherical interpolation between unit vectors a and b (D,); t=0 gives a, t=1 gives b.
    Nearly parallel vectors fall back to the normalised linear blend."""
    a, b = a.double(), b.double()
    cos = torch.clamp(torch.dot(a / a.norm(), b / b.norm()), -1.0, 1.0)
    angle = torch.arccos(cos)
    if float(angle) < 1e-6:
        out = (1 - t) * a + t * b
    else:
        out = (torch.sin((1 - t) * angle) * a + torch.sin(t * angle) * b) / torch.sin(angle)
    return out / out.norm()


def evaluate_interpolation(checkpoint: Path, text_from: str, text_to: str, steps: int = 5, episodes: int = 8,
                           embedding: Path | None = None, seed: int = 0, control_steps: int = CONTROL_STEPS,
                           backend: str = "mujoco_cpu", device: torch.device | str = "cpu") -> dict:
    """-> {"from", "to", "t": [...], "forward_speed": [...], "pelvis_height": [...], "fall_rate": [...]}."""
    if not 2 <= steps <= 33:
        raise PadlError("--steps must be in [2, 33]")
    if not 1 <= episodes <= 64:
        raise PadlError("--episodes must be in [1, 64]")
    for name, text in (("--from", text_from), ("--to", text_to)):
        if not text or not text.strip():
            raise PadlError(f"{name} is empty")
    loaded = load_skill_policy(checkpoint, device)
    z_from, z_to = SkillSpace.load(embedding).encode_text([text_from, text_to])
    ts = [i / (steps - 1) for i in range(steps)]
    latents = torch.stack([slerp(z_from, z_to, t) for t in ts for _ in range(episodes)]).float()
    qpos, qvel = standing_starts(len(latents))
    sample = torch.tensor([i % episodes != 0 for i in range(len(latents))])
    run = roll_out(loaded, qpos, qvel, latents, control_steps, sample=sample, seed=seed, backend=backend)
    forward = (run.root_vel[1:, :, :2] * run.heading[1:]).sum(-1)  # (T, N)
    height = run.root_pos[1:, :, 2]
    fell = (height < EnvConfig().fall_height).any(dim=0)  # (N,)
    per = lambda x: x.reshape(steps, episodes).mean(1)  # noqa: E731
    return {
        "checkpoint": str(checkpoint), "from": text_from, "to": text_to,
        "t": [round(t, 4) for t in ts],
        "forward_speed": [round(float(v), 4) for v in per(forward.mean(0))],
        "pelvis_height": [round(float(v), 4) for v in per(height.mean(0))],
        "fall_rate": [round(float(v), 4) for v in per(fell.double())],
        "episodes": episodes, "control_steps": control_steps, "seed": seed,
    }
