"""Batched forward kinematics of the character in torch.

Bodies are processed level by level (all bodies at one tree depth at once) with
rotation matrices, so the whole tree costs a few dozen tensor operations.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from torch import Tensor

from padl.character.layout import BODY_NAMES, JOINT_GROUPS, QPOS_SIZE
from padl.character.rotations import quat_to_matrix


@dataclass(frozen=True)
class KinematicTree:
    """Offsets and structure of the 17 bodies (padl body order), read from the MJCF.

    Bodies are grouped by tree depth. For level d (d >= 1), `level_parent[d]` indexes
    the parent of each member within level d-1, `level_offsets[d]` (n_d, 3) are the
    members' origins in their parents' frames, and `level_local[d]` indexes each
    member's local rotation in the stacked [3-DoF joints, 1-DoF joints, fixed] list.
    `body_order` maps the concatenated levels back to padl body order.
    """

    three_dof: Tensor  # (J3, 3) hinge indices of 3-DoF joints
    one_dof: Tensor  # (J1,) hinge indices of 1-DoF joints
    rest_local: Tensor  # (J3 + J1 + F, 3, 3) fixed rotation of each body in its parent
    level_parent: tuple[Tensor, ...]
    level_offsets: tuple[Tensor, ...]
    level_local: tuple[Tensor, ...]
    body_order: Tensor  # (B,)


def kinematic_tree(model: mujoco.MjModel) -> KinematicTree:
    ids = [model.body(n).id for n in BODY_NAMES]
    index = {bid: i for i, bid in enumerate(ids)}
    parents = [index.get(int(model.body_parentid[b]), -1) for b in ids]
    depth = [0] * len(ids)
    for i, p in enumerate(parents):  # parents come before children in MJCF order
        depth[i] = 0 if p < 0 else depth[p] + 1
    three, one, three_body, one_body = [], [], [], []
    start = 0
    for _, body, n in JOINT_GROUPS:
        if n == 3:
            three.append([start, start + 1, start + 2])
            three_body.append(BODY_NAMES.index(body))
        else:
            one.append(start)
            one_body.append(BODY_NAMES.index(body))
        start += n
    driven = three_body + one_body
    fixed = [i for i in range(len(ids)) if i not in driven]
    local_slot = {b: k for k, b in enumerate(driven + fixed)}
    rest_quat = np.asarray(model.body_quat[ids])[driven + fixed]
    levels = [[i for i in range(len(ids)) if depth[i] == d] for d in range(max(depth) + 1)]
    position = {b: k for level in levels for k, b in enumerate(level)}
    offsets = np.asarray(model.body_pos[ids], dtype=np.float64)
    return KinematicTree(
        three_dof=torch.tensor(three),
        one_dof=torch.tensor(one),
        rest_local=quat_to_matrix(torch.as_tensor(rest_quat, dtype=torch.float64)),
        level_parent=tuple(torch.tensor([position[parents[b]] for b in lv]) for lv in levels[1:]),
        level_offsets=tuple(torch.as_tensor(offsets[lv]) for lv in levels[1:]),
        level_local=tuple(torch.tensor([local_slot[b] for b in lv]) for lv in levels),
        body_order=torch.tensor(np.argsort(np.concatenate(levels))),
    )


def xyz_hinges_to_matrix(angles: Tensor) -> Tensor:
    """R = Rx(a) Ry(b) Rz(c). (..., 3) -> (..., 3, 3)."""
    s, c = torch.sin(angles), torch.cos(angles)
    sa, sb, sc = s.unbind(-1)
    ca, cb, cc = c.unbind(-1)
    return torch.stack(
        (
            cb * cc, -cb * sc, sb,
            ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb,
            sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb,
        ),
        dim=-1,
    ).unflatten(-1, (3, 3))


def y_hinge_to_matrix(angle: Tensor) -> Tensor:
    """Rotation about y. (...) -> (..., 3, 3)."""
    s, c = torch.sin(angle), torch.cos(angle)
    z, o = torch.zeros_like(angle), torch.ones_like(angle)
    return torch.stack((c, z, s, z, o, z, -s, z, c), dim=-1).unflatten(-1, (3, 3))


def forward_kinematics(qpos: Tensor, tree: KinematicTree) -> tuple[Tensor, Tensor]:
    """World body poses from character qpos.

    qpos (N, 38): root position, root quaternion (w, x, y, z), 31 hinge angles.
    Returns body_pos (N, B, 3) and body_rotmat (N, B, 3, 3), padl body order.
    """
    if qpos.shape[-1] != QPOS_SIZE:
        raise ValueError(f"qpos must have {QPOS_SIZE} columns")
    n = qpos.shape[0]
    dof = qpos[:, 7:]
    rest = tree.rest_local.to(qpos.dtype)
    j3, j1 = tree.three_dof.shape[0], tree.one_dof.shape[0]
    local = torch.cat(
        (
            rest[:j3] @ xyz_hinges_to_matrix(dof[:, tree.three_dof]),
            rest[j3 : j3 + j1] @ y_hinge_to_matrix(dof[:, tree.one_dof]),
            rest[j3 + j1 :].expand(n, -1, 3, 3),
        ),
        dim=1,
    )
    root_q = qpos[:, 3:7] / qpos[:, 3:7].norm(dim=-1, keepdim=True)
    rot = quat_to_matrix(root_q)[:, None] @ local[:, tree.level_local[0]]
    pos = qpos[:, None, 0:3]
    rots, poss = [rot], [pos]
    for parent, offsets, local_idx in zip(tree.level_parent, tree.level_offsets, tree.level_local[1:]):
        parent_rot = rot[:, parent]
        pos = pos[:, parent] + (parent_rot @ offsets.to(qpos.dtype)[..., None]).squeeze(-1)
        rot = parent_rot @ local[:, local_idx]
        rots.append(rot)
        poss.append(pos)
    order = tree.body_order
    return torch.cat(poss, dim=1)[:, order], torch.cat(rots, dim=1)[:, order]
