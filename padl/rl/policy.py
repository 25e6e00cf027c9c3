"""A trained policy loaded from a checkpoint folder: a `padl train` run, a snapshot, an
average or a slim export (`padl.rl.export`: policy and observation normaliser only)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import torch
from torch import Tensor

from padl.checkpoint import read_checkpoint
from padl.errors import PadlError
from padl.rl.config import TrainConfig, train_config_from_saved
from padl.rl.discriminator import JointDiscriminator
from padl.rl.networks import GaussianPolicy
from padl.rl.normalizer import RunningNormalizer
from padl.rl.precision import resolve_bf16


@dataclass
class LoadedPolicy:
    cfg: TrainConfig  # the config it was trained under
    policy: GaussianPolicy
    obs_norm: RunningNormalizer
    discriminator: JointDiscriminator | None  # None in a slim export
    disc_norm: RunningNormalizer | None
    task_weight: float  # the run's last lambda_task (1.0 in a slim export)
    device: torch.device = torch.device("cpu")  # where the networks run
    _mirror: object = field(default=None, repr=False)  # the MirrorActor act_on uses, made on first use

    @property
    def task(self) -> str:
        return self.cfg.task

    @property
    def action_offset(self) -> str:
        return self.cfg.env.action_offset

    @torch.no_grad()
    def act(self, obs: Tensor) -> Tensor:
        """(N, obs) raw observations -> the policy's mean action (N, 31), on obs's device."""
        return self.policy.distribution(self.obs_norm(obs.to(self.device))).mean.to(obs.device)

    @torch.no_grad()
    def act_on(self, obs: Tensor, state, fresh: Tensor | None = None) -> Tensor:
        """(N, obs) raw observations of `state` (a `padl.sim.SimState`) -> the mean action (N, 31),
        through the character's mirror where the config's `mirror` says (`padl.rl.mirror_act`;
        `fresh` (N,) bool: rows that start a new episode, acting as themselves until their
        target is past the threshold)."""
        if self.cfg.mirror.side == "off":
            return self.act(obs)
        if self._mirror is None or self._mirror.config != self.cfg.mirror:
            from padl.rl.mirror_act import MirrorActor

            self._mirror = MirrorActor(self.act, self.task, self.cfg.mirror)
        if fresh is not None:
            self._mirror.forget(fresh)
        return self._mirror.act(obs, state)

    @torch.no_grad()
    def skill_reward(self, s: Tensor, s2: Tensor, z: Tensor) -> Tensor:
        """r_skill of transitions (N, 140) x2 under z (N, D), on s's device (needs the discriminator)."""
        from padl.rl.discriminator import skill_reward

        d, n = self.discriminator, self.disc_norm
        dev = self.device
        return skill_reward(d(n(s.to(dev)), n(s2.to(dev)), z.to(dev))).to(s.device)


def load_policy(checkpoint: Path, device: torch.device | str = "cpu") -> LoadedPolicy:
    """The policy of `checkpoint` on `device`, with its discriminator where the folder holds one."""
    checkpoint = Path(checkpoint)
    config, tensors, _ = read_checkpoint(checkpoint)
    if "train" not in config or "policy" not in tensors or "obs_norm" not in tensors:
        raise PadlError(f"{checkpoint}: not a policy checkpoint")
    cfg = train_config_from_saved(config["train"], f"{checkpoint}/config.yaml")
    try:
        obs_dim = tensors["obs_norm"]["mean"].numel()
        policy = GaussianPolicy(obs_dim, tensors["policy"]["log_std"].numel(), cfg.network,
                                bf16=resolve_bf16(cfg.network.bf16_policy, device))
        policy.load_state_dict(tensors["policy"])
        norm = RunningNormalizer(obs_dim)
        norm.load_state_dict(tensors["obs_norm"])
        disc = disc_norm = None
        if "discriminator" in tensors and "disc_norm" in tensors:
            char = tensors["disc_norm"]["mean"].numel()
            latent = tensors["discriminator"]["net.0.weight"].shape[1] - 2 * char
            disc = JointDiscriminator(char, latent, cfg.network.disc_hidden, bf16=resolve_bf16(cfg.network.bf16, device))
            disc.load_state_dict(tensors["discriminator"])
            disc_norm = RunningNormalizer(char)
            disc_norm.load_state_dict(tensors["disc_norm"])
    except (KeyError, RuntimeError, TypeError, AttributeError) as exc:
        raise PadlError(f"{checkpoint}: its tensors do not fit its config ({type(exc).__name__})") from None
    weight = float(tensors["task_weight"]) if "task_weight" in tensors else 1.0
    device = torch.device(device)
    on = lambda m: None if m is None else m.to(device)  # noqa: E731
    return LoadedPolicy(cfg, on(policy.eval()), on(norm), on(disc), on(disc_norm), weight, device)
