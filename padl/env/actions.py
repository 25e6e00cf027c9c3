"""Policy actions -> PD targets, as a pure batched function.

The action has one number per hinge (31), laid out like the hinges:
- a 3-DoF joint reads its three numbers as an exponential map (axis * angle),
  scaled so that |a| = 1 reaches the largest limit of its hinges (capped at pi),
  converted to a quaternion and decomposed exactly into its x, y, z hinge angles;
- a 1-DoF joint maps a linearly: with offset "mid_range" (ASE's), [-1, 1] onto its
  range (0 -> mid-range, a half-bent elbow or knee); with "default_pose", 0 -> 0 rad
  (straight) and |a| = 1 -> its largest limit, like the 3-DoF joints.
Targets are then clipped to the joint ranges. Action 0 is the default pose for
3-DoF joints either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.layout import CharacterLayout
from padl.character.rotations import exp_map_to_quat, quat_to_exp_map, quat_to_xyz_hinges, xyz_hinges_to_quat


@dataclass(frozen=True)
class ActionMapping:
    three_dof: Tensor  # (J3, 3) hinge indices
    exp_scale: Tensor  # (J3,) radians per unit action
    one_dof: Tensor  # (J1,) hinge indices
    one_mid: Tensor  # (J1,)
    one_scale: Tensor  # (J1,) radians per unit action
    low: Tensor  # (31,)
    high: Tensor  # (31,)

    @property
    def size(self) -> int:
        return int(self.low.numel())


ACTION_OFFSETS = ("mid_range", "default_pose")


def make_action_mapping(layout: CharacterLayout, offset: str = "mid_range") -> ActionMapping:
    if offset not in ACTION_OFFSETS:
        raise ValueError(f"action offset must be one of {ACTION_OFFSETS}, got {offset!r}")
    low = torch.as_tensor(layout.dof_low, dtype=torch.float32)
    high = torch.as_tensor(layout.dof_high, dtype=torch.float32)
    three, scale, one = [], [], []
    for _, start, size in layout.joint_dof_slices:
        if size == 3:
            ids = [start, start + 1, start + 2]
            three.append(ids)
            scale.append(min(float(torch.maximum(low[ids].abs(), high[ids].abs()).max()), math.pi))
        else:
            one.append(start)
    one_t = torch.tensor(one, dtype=torch.long)
    if offset == "mid_range":
        one_mid, one_scale = 0.5 * (low[one_t] + high[one_t]), 0.5 * (high[one_t] - low[one_t])
    else:
        one_mid = torch.zeros(len(one))
        one_scale = torch.maximum(low[one_t].abs(), high[one_t].abs()).clamp(max=math.pi)
    return ActionMapping(
        three_dof=torch.tensor(three, dtype=torch.long),
        exp_scale=torch.tensor(scale, dtype=torch.float32),
        one_dof=one_t,
        one_mid=one_mid,
        one_scale=one_scale,
        low=low,
        high=high,
    )


def action_to_pd_targets(actions: Tensor, mapping: ActionMapping) -> Tensor:
    """(N, 31) actions -> (N, 31) PD target hinge angles in radians, within the joint ranges."""
    targets = torch.empty_like(actions)
    exp_map = actions[:, mapping.three_dof] * mapping.exp_scale[None, :, None].to(actions.dtype)
    targets[:, mapping.three_dof] = quat_to_xyz_hinges(exp_map_to_quat(exp_map))
    targets[:, mapping.one_dof] = mapping.one_mid.to(actions.dtype) + mapping.one_scale.to(
        actions.dtype
    ) * actions[:, mapping.one_dof]
    return torch.clamp(targets, mapping.low.to(actions.dtype), mapping.high.to(actions.dtype))


def pd_targets_to_actions(targets: Tensor, mapping: ActionMapping) -> Tensor:
    """The inverse of `action_to_pd_targets` for targets inside the joint ranges:
    (N, 31) hinge angles -> (N, 31) actions that map back onto them."""
    actions = torch.empty_like(targets)
    exp_map = quat_to_exp_map(xyz_hinges_to_quat(targets[:, mapping.three_dof]))
    actions[:, mapping.three_dof] = exp_map / mapping.exp_scale[None, :, None].to(targets.dtype)
    actions[:, mapping.one_dof] = (targets[:, mapping.one_dof] - mapping.one_mid.to(targets.dtype)) / mapping.one_scale.to(
        targets.dtype)
    return actions
