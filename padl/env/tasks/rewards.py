"""Task rewards exactly as PADL states them, as pure batched functions.

All inputs are world-frame tensors with a leading batch dimension N; planar
quantities are (N, 2) on the ground plane.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

LOCATION_NEAR = 2.0  # m: inside this radius the location reward is constant
APPROACH_SPEED = 0.5  # m/s: the velocity term of the location and strike rewards pays fully from it
STRIKE_TIPPED = 0.3  # u* . up below this: the block counts as knocked over


def compute_facing_reward(facing_dir: Tensor, target_dir: Tensor, cap: float = 0.5) -> Tensor:
    """r = min(d . d*, cap), cap 0.5 in the paper (flat within 60 degrees of d*).
    facing_dir (N,2) the character's facing on the floor (unit), target_dir (N,2) the goal
    direction (unit) -> (N,)."""
    return torch.clamp((facing_dir * target_dir).sum(-1), max=cap)


def compute_stillness(root_vel: Tensor) -> Tensor:
    """exp(-|v|^2) of the pelvis's ground velocity v (N,2) in m/s -> (N,): 1 standing, 0.24 at a
    walk's 1.2 m/s, near 0 running (the facing task's reward for turning on the spot)."""
    return torch.exp(-(root_vel * root_vel).sum(-1))


def compute_facing_error_deg(facing_dir: Tensor, target_dir: Tensor) -> Tensor:
    """Angle in degrees, in [0, 180], between facing_dir and target_dir (N,2), both unit -> (N,)."""
    return torch.rad2deg(torch.acos((facing_dir * target_dir).sum(-1).clamp(-1, 1)))


def _direction_to(root_pos: Tensor, target_pos: Tensor) -> tuple[Tensor, Tensor]:
    """(N,2) each -> distance (N,) and the unit direction (N,2) from root_pos to target_pos
    (zero where they coincide)."""
    delta = target_pos - root_pos
    dist = delta.norm(dim=-1)
    return dist, delta / dist.clamp_min(1e-6)[:, None]


def compute_heading_velocity_terms(root_pos: Tensor, root_vel: Tensor, target_pos: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Distance to the target and the root velocity along / across the direction to it.
    root_pos, root_vel, target_pos (N,2) -> distance (N,), v_proj (N,), v_perp (N,) >= 0."""
    dist, direction = _direction_to(root_pos, target_pos)
    v_proj = (root_vel * direction).sum(-1)
    v_perp = (root_vel - v_proj[:, None] * direction).norm(dim=-1)
    return dist, v_proj, v_perp


def velocity_toward(speed: Tensor, root_pos: Tensor, target_pos: Tensor) -> Tensor:
    """A ground velocity of `speed` (N,) pointed from root_pos at target_pos (N,2) -> (N,2);
    zero where the two coincide."""
    dist, direction = _direction_to(root_pos, target_pos)
    return torch.where((dist > 1e-6)[:, None], speed[:, None] * direction, torch.zeros_like(direction))


def compute_facing_toward(facing_dir: Tensor, root_pos: Tensor, target_pos: Tensor) -> Tensor:
    """d . (the unit direction from root_pos to target_pos): 1 facing the target, -1 facing away,
    0 where the two coincide. facing_dir (N,2) unit, root_pos, target_pos (N,2) -> (N,)."""
    return (facing_dir * _direction_to(root_pos, target_pos)[1]).sum(-1)


def compute_point_direction(root_pos: Tensor, point: Tensor, previous: Tensor, min_dist: float = 0.1) -> Tensor:
    """The unit direction from root_pos to point (N,2) each; `previous` (N,2) where the two lie
    closer than min_dist (m), whose direction is undefined -> (N,2)."""
    dist, direction = _direction_to(root_pos, point)
    return torch.where((dist > min_dist)[:, None], direction, previous)


def compute_approach_rewards(root_pos: Tensor, root_vel: Tensor, target_pos: Tensor,
                             speed: float = APPROACH_SPEED) -> tuple[Tensor, Tensor, Tensor]:
    """r_pos = exp(-0.25 |x* - x|^2); r_vel = exp(-0.25 (max(speed - v_proj, 0) + 0.1 v_perp)),
    speed 0.5 m/s in the paper. (N,2) each -> r_pos (N,), r_vel (N,), distance (N,)."""
    dist, v_proj, v_perp = compute_heading_velocity_terms(root_pos, root_vel, target_pos)
    r_pos = torch.exp(-0.25 * dist**2)
    r_vel = torch.exp(-0.25 * (torch.clamp(speed - v_proj, min=0.0) + 0.1 * v_perp))
    return r_pos, r_vel, dist


def compute_location_reward(root_pos: Tensor, root_vel: Tensor, target_pos: Tensor, near: float = LOCATION_NEAR,
                            speed: float = APPROACH_SPEED) -> Tensor:
    """r = 0.2 r_pos + 0.8 r_vel while |x* - x| > near (2 m in the paper), else 0.8; r_vel
    pays fully from `speed` toward the target. (N,2) each -> (N,)."""
    r_pos, r_vel, dist = compute_approach_rewards(root_pos, root_vel, target_pos, speed)
    return torch.where(dist > near, 0.2 * r_pos + 0.8 * r_vel, torch.full_like(dist, 0.8))


def compute_block_up(block_quat: Tensor) -> Tensor:
    """u* . up: the z component of the block's local up axis in the world. (N,4) -> (N,)."""
    x, y = block_quat[..., 1], block_quat[..., 2]
    return 1.0 - 2.0 * (x * x + y * y)  # the (z, z) entry of the block's rotation matrix


def compute_strike_reward(root_pos: Tensor, root_vel: Tensor, target_pos: Tensor, block_quat: Tensor,
                          speed: float = APPROACH_SPEED) -> Tensor:
    """r = 0.2 r_pos + 0.8 r_vel + 0.8 r_knock while u* . up >= 0.3, else 1.4;
    r_knock = 1 - u* . up. root_pos, root_vel, target_pos (N,2), block_quat (N,4) -> (N,)."""
    r_pos, r_vel, _ = compute_approach_rewards(root_pos, root_vel, target_pos, speed)
    up = compute_block_up(block_quat)
    standing = 0.2 * r_pos + 0.8 * r_vel + 0.8 * (1.0 - up)
    return torch.where(up >= STRIKE_TIPPED, standing, torch.full_like(up, 1.4))


def update_task_weight(weight: float, mean_task_reward: float, target: float, gain: float,
                       low: float = 0.5, high: float = 3.0, eps: float = 1e-4) -> float:
    """Adaptive lambda_task after an epoch:
    lambda <- exp(log lambda + k_p (log(r_target + eps) - log(mean r_task + eps))), clamped."""
    log_w = math.log(weight) + gain * (math.log(target + eps) - math.log(max(mean_task_reward, 0.0) + eps))
    return float(min(max(math.exp(log_w), low), high))
