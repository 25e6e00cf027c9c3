"""Geometry of the character against the floor: the lowest point of each body's geoms."""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np
import torch
from torch import Tensor

from padl.character.layout import BODY_NAMES, load_character_model
from padl.character.rotations import quat_to_matrix


@lru_cache(maxsize=1)
def _geoms() -> list[tuple[int, int, np.ndarray, Tensor, Tensor]]:
    m = load_character_model()
    ids = {m.body(b).id: k for k, b in enumerate(BODY_NAMES)}
    out = []
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        if body in ids:
            out.append((ids[body], int(m.geom_type[g]), m.geom_size[g].copy(),
                        torch.as_tensor(m.geom_pos[g]), quat_to_matrix(torch.as_tensor(m.geom_quat[g]))))
    return out


def lowest_body_points(body_pos: Tensor, body_rotmat: Tensor) -> Tensor:
    """Lowest z of every body's collision geoms (spheres, capsules, cylinders, boxes).
    body_pos (N,B,3), body_rotmat (N,B,3,3) -> (N,B)."""
    low = torch.full(body_pos.shape[:2], float("inf"), dtype=body_pos.dtype)
    for k, kind, size, gpos, grot in _geoms():
        rot = body_rotmat[:, k] @ grot.to(body_pos.dtype)
        cz = body_pos[:, k, 2] + (body_rotmat[:, k] @ gpos.to(body_pos.dtype))[:, 2]
        axis_z = rot[:, 2, 2].abs()
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            z = cz - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            z = cz - size[1] * axis_z - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            z = cz - size[1] * axis_z - size[0] * torch.sqrt((1 - axis_z**2).clamp(min=0))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            z = cz - (rot[:, 2, :].abs() * torch.as_tensor(size, dtype=body_pos.dtype)).sum(-1)
        else:
            continue
        low[:, k] = torch.minimum(low[:, k], z)
    return low
