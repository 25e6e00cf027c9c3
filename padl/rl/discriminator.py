"""The joint discriminator D(s, s', z) and its loss, exactly as PADL states it:

    L = -E_real[log D] - w_D E_policy[log(1 - D)] - (1 - w_D) E_other[log(1 - D)]
        + w_gp E_real[|grad D|^2]

real = transitions of the clip that z encodes; policy = the policy's transitions
under z; other = transitions of other clips paired with z. D = sigmoid(logit);
the gradient penalty is taken on the logit with respect to the transition
inputs (s, s'), as in AMP/ASE. Skill reward r = -log(max(1 - D, 1e-4)).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from padl.rl.precision import mixed_forward


@dataclass
class DiscriminatorLoss:
    total: Tensor
    real: Tensor  # -E[log D] over real transitions
    policy: Tensor  # -E[log(1 - D)] over policy transitions
    other: Tensor  # -E[log(1 - D)] over other clips' transitions
    grad_penalty: Tensor  # E[|grad logit|^2] at the real transitions


class JointDiscriminator(nn.Module):
    """MLP over [s, s', z] -> one logit."""

    def __init__(self, obs_dim: int, latent_dim: int, hidden: tuple[int, ...] = (256, 256), bf16: bool = False):
        super().__init__()
        self.bf16 = bf16  # hidden layers in bfloat16 (padl.rl.precision); the output layer float32
        layers, width = [], 2 * obs_dim + latent_dim
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, s: Tensor, s_next: Tensor, z: Tensor) -> Tensor:
        """(B, obs), (B, obs), (B, latent) -> logits (B,)."""
        return mixed_forward(self.net, torch.cat((s, s_next, z), dim=-1), self.bf16).squeeze(-1)


def discriminator_loss(
    logits_real: Tensor, logits_policy: Tensor, logits_other: Tensor, real_inputs: tuple[Tensor, ...],
    w_d: float, w_gp: float, penalised: int | None = None,
) -> DiscriminatorLoss:
    """The loss above from the three groups' logits; `real_inputs` are the tensors (requiring
    grad) that the first `penalised` (default: all) of `logits_real` were computed from, for the
    gradient penalty, which is averaged over those rows."""
    real = F.softplus(-logits_real).mean()  # -log sigmoid(l)
    policy = F.softplus(logits_policy).mean()  # -log(1 - sigmoid(l))
    other = F.softplus(logits_other).mean() if logits_other.numel() else logits_real.new_zeros(())
    grads = torch.autograd.grad(logits_real[:penalised].sum(), real_inputs, create_graph=True)
    penalty = sum((g**2).sum(-1) for g in grads).mean()
    total = real + w_d * policy + (1.0 - w_d) * other + w_gp * penalty
    return DiscriminatorLoss(total, real, policy, other, penalty)


def skill_reward(logits: Tensor) -> Tensor:
    """r_skill = -log(max(1 - D, 1e-4)), D = sigmoid(logits). (B,) -> (B,)."""
    one_minus_d = torch.sigmoid(-logits)
    return -torch.log(torch.clamp(one_minus_d, min=1e-4))
