"""Policy, value and discriminator MLPs (separate networks, ReLU), with size presets."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from padl.character.layout import LOWER_BODY_JOINTS, NUM_DOFS, joint_hinge_indices
from padl.errors import PadlError
from padl.rl.precision import mixed_forward

PRESETS: dict[str, tuple[int, ...]] = {
    "paper": (1024, 1024, 512),
    "cpu": (256, 256),
}


@dataclass
class NetworkConfig:
    """Network sizes, exploration noise and precision (`network:` in a recipe)."""

    preset: str = "cpu"  # hidden layers of the policy, value and discriminator: cpu [256, 256], paper [1024, 1024, 512]
    hidden_layers: tuple[int, ...] | None = None  # policy and value hidden layers instead of the preset's
    discriminator_hidden: tuple[int, ...] | None = None  # discriminator hidden layers instead of the preset's
    log_std: float = -2.9  # log std of the actions (fixed unless learn_std); ASE fixes it at -2.9
    log_std_lower_body: float | None = None  # log std of the abdomen, hip, knee and ankle actions instead of log_std
    learn_std: bool = False  # learn the log std instead of fixing it
    # bfloat16 products in the value and discriminator networks: None = where the CPU multiplies
    # bfloat16 in hardware (AMX, AVX-512 BF16), false = float32 (the paper)
    bf16: bool | None = None
    # bfloat16 products in the policy's hidden layers, in the rollout and in the update alike (so
    # PPO's ratio compares like with like); None = where the CPU multiplies bfloat16 in hardware,
    # false = float32 (docs/scale.md, "The learning tax")
    bf16_policy: bool | None = False

    def __post_init__(self):
        if self.preset not in PRESETS:
            raise PadlError(f"network.preset must be one of {', '.join(sorted(PRESETS))}, got {self.preset!r}")

    @property
    def hidden(self) -> tuple[int, ...]:
        return self.hidden_layers if self.hidden_layers is not None else PRESETS[self.preset]

    @property
    def disc_hidden(self) -> tuple[int, ...]:
        return tuple(self.discriminator_hidden) if self.discriminator_hidden is not None else PRESETS[self.preset]


def mlp(inputs: int, hidden: tuple[int, ...], outputs: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    width = inputs
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, outputs))
    return nn.Sequential(*layers)


def initial_log_std(cfg: NetworkConfig, action_dim: int) -> Tensor:
    """(action_dim,) initial (or fixed) log std of the policy's actions."""
    log_std = torch.full((action_dim,), cfg.log_std)
    if cfg.log_std_lower_body is not None:
        if action_dim != NUM_DOFS:
            raise ValueError(f"log_std_lower_body needs the character's {NUM_DOFS} actions, got {action_dim}")
        log_std[joint_hinge_indices(LOWER_BODY_JOINTS)] = cfg.log_std_lower_body
    return log_std


class GaussianPolicy(nn.Module):
    """pi(a | s, g, z): a diagonal Gaussian whose mean comes from an MLP."""

    def __init__(self, obs_dim: int, action_dim: int, cfg: NetworkConfig, bf16: bool = False):
        super().__init__()
        self.mean = mlp(obs_dim, cfg.hidden, action_dim)
        self.bf16 = bf16  # hidden layers in bfloat16 (padl.rl.precision); the mean's output layer float32
        nn.init.uniform_(self.mean[-1].weight, -0.01, 0.01)  # start near the default pose
        nn.init.zeros_(self.mean[-1].bias)
        self.log_std = nn.Parameter(initial_log_std(cfg, action_dim), requires_grad=cfg.learn_std)

    def distribution(self, obs: Tensor) -> torch.distributions.Normal:
        # no argument validation: ~50 us per call, and NaN actions are refused by the simulator anyway
        return torch.distributions.Normal(mixed_forward(self.mean, obs, self.bf16), self.log_std.exp().expand(obs.shape[0], -1),
                                          validate_args=False)

    def log_prob(self, obs: Tensor, actions: Tensor) -> Tensor:
        return self.distribution(obs).log_prob(actions).sum(-1)


class ValueNet(nn.Module):
    def __init__(self, obs_dim: int, cfg: NetworkConfig, bf16: bool = False):
        super().__init__()
        self.net = mlp(obs_dim, cfg.hidden, 1)
        self.bf16 = bf16  # hidden layers in bfloat16 (padl.rl.precision); the output layer float32

    def forward(self, obs: Tensor) -> Tensor:
        return mixed_forward(self.net, obs, self.bf16).squeeze(-1)
