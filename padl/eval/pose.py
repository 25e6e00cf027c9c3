"""Pose features and the pose distance of the coverage measures, as pure batched functions.

A state's pose is the positions of 23 points of the character: the 17 bodies' origins and the
6 key points of the observation (right hand, left hand, right foot, left foot, sword tip, shield
centre), in the heading frame: origin on the floor under the pelvis, x along the direction the
pelvis faces, z up. Each point's z is its height above the floor, so the pelvis's point is
(0, 0, root height). The distance of two poses is the mean over the points of the Euclidean
distance between a point and its counterpart, in metres (the mean per-point position error).
It does not depend on where the character stands or which way it faces.
"""

from __future__ import annotations

import torch
from torch import Tensor

from padl.character.kinematics import KinematicTree, forward_kinematics
from padl.character.observation import ObservationIndices, compute_key_points
from padl.character.rotations import heading_angle, matrix_to_quat, rotate_about_z

NUM_POINTS = 23  # 17 body origins + 6 key points


def heading_frame_points(points: Tensor, root_pos: Tensor, root_quat: Tensor) -> Tensor:
    """World points (N, P, 3) of characters with root_pos (N, 3), root_quat (N, 4) (w, x, y, z)
    -> (N, P, 3) in each character's heading frame (origin on the floor under the pelvis)."""
    yaw = heading_angle(root_quat.to(points.dtype))
    ground = torch.cat((root_pos[:, :2], torch.zeros_like(root_pos[:, :1])), dim=1).to(points.dtype)
    rel = points - ground[:, None, :]
    return rotate_about_z(rel, torch.cos(yaw)[:, None], -torch.sin(yaw)[:, None])


def pose_points(qpos: Tensor, tree: KinematicTree, idx: ObservationIndices) -> Tensor:
    """The pose features of character states qpos (N, 38) -> (N, 23, 3) metres, float64:
    forward kinematics, the 17 body origins then the 6 key points, in the heading frame."""
    qpos = qpos.double()
    pos, rot = forward_kinematics(qpos, tree)
    key = compute_key_points(pos, matrix_to_quat(rot), idx.key_bodies, idx.key_offsets.double())
    return heading_frame_points(torch.cat((pos, key), dim=1), qpos[:, 0:3], qpos[:, 3:7])


def pose_distances(a: Tensor, b: Tensor) -> Tensor:
    """Mean per-point distance (m) between every pose of a (n, P, 3) and every pose of b (k, P, 3)
    -> (n, k). Exact differences (no matrix-product shortcut), so equal poses are 0 apart."""
    if a.shape[1:] != b.shape[1:] or a.shape[-1] != 3:
        raise ValueError(f"pose batches must be (n, P, 3) with the same P, got {tuple(a.shape)} and {tuple(b.shape)}")
    a, b = a.double().transpose(0, 1), b.double().transpose(0, 1)  # (P, n, 3), (P, k, 3)
    return torch.cdist(a, b, compute_mode="donot_use_mm_for_euclid_dist").mean(dim=0)
