"""The character observation (the paper's state s), as pure batched functions.

Layout of `compute_character_observation` (N, 140), all in the character's
heading frame (origin at the pelvis, x along its facing, z up):

| slice     | size | content                                                      |
|-----------|------|--------------------------------------------------------------|
| 0         | 1    | root height above the floor (m)                              |
| 1:7       | 6    | root rotation in the heading frame (tangent, normal)         |
| 7:10      | 3    | root linear velocity (m/s)                                   |
| 10:13     | 3    | root angular velocity (rad/s)                                |
| 13:91     | 78   | 13 joints' local rotations (tangent, normal), joint order    |
| 91:122    | 31   | hinge velocities (rad/s), qvel order                         |
| 122:140   | 18   | right hand, left hand, right foot, left foot, sword tip,     |
|           |      | shield centre positions relative to the pelvis (m)           |
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.layout import CharacterLayout
from padl.character.rotations import (
    heading_angle,
    quat_rotate,
    quat_to_tan_norm,
    rotate_about_z,
    xyz_tan_norm_from_sin_cos,
    y_tan_norm_from_sin_cos,
)


@dataclass(frozen=True)
class ObservationIndices:
    """Index tensors that tell the observation which hinges form which joint."""

    three_dof: Tensor  # (J3, 3) hinge indices of the 3-DoF joints
    three_dof_slot: Tensor  # (J3,) their positions in joint order
    one_dof: Tensor  # (J1,) hinge index of each 1-DoF joint
    one_dof_slot: Tensor  # (J1,)
    key_bodies: Tensor  # (K,) body indices of the key points
    key_offsets: Tensor  # (K, 3) offsets in those bodies' frames
    joint_order: Tensor  # (J,) position of each joint in [3-DoF joints, 1-DoF joints]

    @property
    def num_joints(self) -> int:
        return len(self.three_dof_slot) + len(self.one_dof_slot)


def observation_indices(layout: CharacterLayout) -> ObservationIndices:
    three, three_slot, one, one_slot = [], [], [], []
    for slot, (_, start, size) in enumerate(layout.joint_dof_slices):
        if size == 3:
            three.append([start, start + 1, start + 2])
            three_slot.append(slot)
        else:
            one.append(start)
            one_slot.append(slot)
    return ObservationIndices(
        three_dof=torch.tensor(three, dtype=torch.long),
        three_dof_slot=torch.tensor(three_slot, dtype=torch.long),
        one_dof=torch.tensor(one, dtype=torch.long),
        one_dof_slot=torch.tensor(one_slot, dtype=torch.long),
        key_bodies=torch.as_tensor(layout.key_point_bodies, dtype=torch.long),
        key_offsets=torch.as_tensor(layout.key_point_offsets, dtype=torch.float32),
        joint_order=torch.argsort(torch.tensor(three_slot + one_slot)),
    )


def observation_size(idx: ObservationIndices, num_hinges: int) -> int:
    return 1 + 6 + 3 + 3 + 6 * idx.num_joints + num_hinges + 3 * len(idx.key_bodies)


def compute_key_points(body_pos: Tensor, body_quat: Tensor, key_bodies: Tensor, key_offsets: Tensor) -> Tensor:
    """World positions of points fixed in bodies.

    body_pos (N,B,3), body_quat (N,B,4), key_bodies (K,), key_offsets (K,3) -> (N,K,3).
    """
    pos = body_pos[:, key_bodies]
    quat = body_quat[:, key_bodies]
    return pos + quat_rotate(quat, key_offsets.to(pos.dtype).expand_as(pos))


def compute_joint_tan_norms(dof_pos: Tensor, idx: ObservationIndices) -> Tensor:
    """Local rotation of every joint from its hinge angles, as (tangent, normal).
    (N,31) -> (N,J,6), joint order."""
    sin, cos = torch.sin(dof_pos), torch.cos(dof_pos)
    three = xyz_tan_norm_from_sin_cos(sin[:, idx.three_dof], cos[:, idx.three_dof])
    one = y_tan_norm_from_sin_cos(sin[:, idx.one_dof], cos[:, idx.one_dof])
    return torch.cat((three, one), dim=1)[:, idx.joint_order]


def compute_heading_features(
    root_pos: Tensor,
    root_quat: Tensor,
    root_lin_vel: Tensor,
    root_ang_vel: Tensor,
    dof_pos: Tensor,
    key_pos: Tensor,
    idx: ObservationIndices,
) -> Tensor:
    """The heading-frame parts of the observation, (N, 12 + 6 J + 3 K):
    root tangent/normal (6), root linear (3) and angular (3) velocity, joint
    tangents/normals (6 J, joint order), key points relative to the pelvis (3 K).

    root_pos (N,3), root_quat (N,4), root_lin_vel (N,3), root_ang_vel (N,3) world frame;
    dof_pos (N,31); key_pos (N,K,3) world positions of the key points.
    """
    root_tan_norm = quat_to_tan_norm(root_quat).view(-1, 2, 3)
    # heading = direction of the root's x axis on the floor (its tangent's x, y)
    fx, fy = root_tan_norm[:, 0, 0:1], root_tan_norm[:, 0, 1:2]
    inv_len = torch.rsqrt((fx * fx + fy * fy).clamp_min(1e-12))
    cos, sin = fx * inv_len, fy * inv_len
    vectors = torch.cat(
        (root_tan_norm, root_lin_vel[:, None], root_ang_vel[:, None], key_pos - root_pos[:, None, :]), dim=1
    )
    local = rotate_about_z(vectors, cos, -sin).flatten(1)  # into the heading frame
    joints = compute_joint_tan_norms(dof_pos, idx).flatten(1)
    return torch.cat((local[:, :12], joints, local[:, 12:]), dim=-1)


def heading_planar_velocity(root_quat: Tensor, root_lin_vel: Tensor) -> Tensor:
    """The root's ground velocity in its own heading frame: (forward, left) in m/s.
    root_quat (N,4) wxyz and root_lin_vel (N,3) world frame -> (N,2)."""
    h = heading_angle(root_quat)
    return rotate_about_z(root_lin_vel, torch.cos(h), -torch.sin(h))[:, :2]


def assemble_observation(root_height: Tensor, features: Tensor, dof_vel: Tensor, num_joints: int) -> Tensor:
    """(N,), (N, 12 + 6 J + 3 K), (N, 31) -> the observation (N, 140), layout in the module docstring."""
    split = 12 + 6 * num_joints
    return torch.cat((root_height[:, None], features[:, :split], dof_vel, features[:, split:]), dim=-1)


def compute_character_observation(
    root_pos: Tensor,
    root_quat: Tensor,
    root_lin_vel: Tensor,
    root_ang_vel: Tensor,
    dof_pos: Tensor,
    dof_vel: Tensor,
    key_pos: Tensor,
    idx: ObservationIndices,
) -> Tensor:
    """The character state in its heading frame; see the module docstring for the layout.

    root_pos (N,3), root_quat (N,4), root_lin_vel (N,3), root_ang_vel (N,3) world frame;
    dof_pos, dof_vel (N,31); key_pos (N,K,3) world positions of the key points.
    Returns (N, 19 + 6 J + 31 + 3 K) = (N, 140). Invariant to rotating the character
    about z and to moving it across the floor.
    """
    features = compute_heading_features(root_pos, root_quat, root_lin_vel, root_ang_vel, dof_pos, key_pos, idx)
    return assemble_observation(root_pos[:, 2], features, dof_vel, idx.num_joints)


def observe_state(state, idx: ObservationIndices) -> Tensor:
    """The observation of a `padl.sim.SimState`. -> (N, 140). The simulator's own
    when it provides one (same values)."""
    if state.character_obs is not None:
        return state.character_obs
    key_pos = compute_key_points(state.body_pos, state.body_quat, idx.key_bodies, idx.key_offsets)
    return compute_character_observation(
        state.root_pos, state.root_quat, state.root_lin_vel, state.root_ang_vel,
        state.dof_pos, state.dof_vel, key_pos, idx,
    )


def mirrored_observation(state, idx: ObservationIndices, tree) -> Tensor:
    """The observation (N, 140) of the mirror image of `state`'s character: the pose and
    velocities reflected about the character's sagittal plane (`padl.character.mirror`), its key
    points from the forward kinematics of the mirrored pose (`tree`, a
    `padl.character.kinematics.KinematicTree`). The sword's tip stays on the right hand and the
    shield's centre on the left forearm: the mirrored character holds its props as the real one
    does, so its observation is one the policy met in training. Equals `observe_state` of the
    mirrored state where one is simulated."""
    from padl.character.kinematics import forward_kinematics
    from padl.character.mirror import mirror_hinges, mirror_pseudovectors, mirror_qpos, mirror_vectors

    qpos = mirror_qpos(state.character_qpos().double())
    body_pos, body_rot = forward_kinematics(qpos, tree)
    offsets = idx.key_offsets.to(qpos.dtype)
    key_pos = body_pos[:, idx.key_bodies] + (body_rot[:, idx.key_bodies] @ offsets[..., None]).squeeze(-1)
    dtype = state.root_pos.dtype
    return compute_character_observation(
        qpos[:, 0:3].to(dtype), qpos[:, 3:7].to(dtype), mirror_vectors(state.root_lin_vel),
        mirror_pseudovectors(state.root_ang_vel), qpos[:, 7:].to(dtype), mirror_hinges(state.dof_vel),
        key_pos.to(dtype), idx,
    )
