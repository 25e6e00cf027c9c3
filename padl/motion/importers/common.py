"""Shared conversion steps: joint rotations -> hinge angles, resampling, grounding."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import torch

from padl.character.kinematics import forward_kinematics, kinematic_tree
from padl.character.layout import BODY_NAMES, QPOS_SIZE, default_layout, load_character_model
from padl.character.rotations import quat_normalize, quat_to_xyz_hinges, wrap_angle
from padl.errors import PadlError


def _violation(angles: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    return (torch.clamp(low - angles, min=0) + torch.clamp(angles - high, min=0)).sum(-1)


def three_hinges_within_limits(q: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """Exact x-y-z hinge angles of rotations q (T,4). Every rotation has two such
    decompositions, (a, b, c) and (a + pi, pi - b, c + pi); per frame take the one
    that violates the joint limits (3,) least, then clip to the limits."""
    first = quat_to_xyz_hinges(q)
    second = wrap_angle(first + torch.tensor([math.pi, 0.0, math.pi], dtype=q.dtype))
    second[:, 1] = wrap_angle(math.pi - first[:, 1])
    pick_second = (_violation(second, low, high) < _violation(first, low, high) - 1e-9)[:, None]
    return torch.clamp(torch.where(pick_second, second, first), low, high)


def twist_about_y(q: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """Angle of the twist of rotations q (T,4) about the y axis (swing-twist split), clipped."""
    return torch.clamp(wrap_angle(2.0 * torch.atan2(q[:, 2], q[:, 0])), low, high)


def hinges_from_joint_rotations(local: dict[str, torch.Tensor]) -> torch.Tensor:
    """Local rotations (T,4) per joint group name (JOINT_GROUPS) -> hinge angles (T,31)."""
    layout = default_layout()
    low = torch.as_tensor(layout.dof_low, dtype=torch.float64)
    high = torch.as_tensor(layout.dof_high, dtype=torch.float64)
    frames = next(iter(local.values())).shape[0]
    out = torch.zeros(frames, layout.num_dofs, dtype=torch.float64)
    for name, start, size in layout.joint_dof_slices:
        if name not in local:
            continue
        q = quat_normalize(local[name].double())
        span = slice(start, start + size)
        if size == 3:
            out[:, span] = three_hinges_within_limits(q, low[span], high[span])
        else:
            out[:, start] = twist_about_y(q, low[start], high[start])
    return out


def resample_uniform(times: np.ndarray, qpos: np.ndarray, fps: float) -> np.ndarray:
    """Resample frames at `times` (T,) to a uniform `fps`: linear for positions and hinges,
    normalised linear (nlerp, on the same hemisphere) for the root quaternion."""
    t_new = np.arange(0.0, times[-1] + 1e-9, 1.0 / fps)
    out = np.empty((len(t_new), qpos.shape[1]))
    quat = qpos[:, 3:7].copy()
    for i in range(1, len(quat)):  # keep consecutive quaternions on one hemisphere
        if np.dot(quat[i], quat[i - 1]) < 0:
            quat[i] = -quat[i]
    src = np.concatenate((qpos[:, :3], quat, qpos[:, 7:]), axis=1)
    for j in range(src.shape[1]):
        out[:, j] = np.interp(t_new, times, src[:, j])
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    return out


@lru_cache(maxsize=1)
def _foot_corners() -> tuple[torch.Tensor, torch.Tensor]:
    """Body indices (2,) and the 8 box corners (2, 8, 3) of the feet in their body frames."""
    m = load_character_model()
    bodies, corners = [], []
    signs = torch.tensor([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=torch.float64)
    for foot in ("right_foot", "left_foot"):
        g = m.geom(foot).id
        bodies.append(BODY_NAMES.index(foot))
        corners.append(torch.as_tensor(m.geom_pos[g]) + signs * torch.as_tensor(m.geom_size[g]))
    return torch.tensor(bodies), torch.stack(corners)


def lowest_foot_points(qpos: torch.Tensor) -> torch.Tensor:
    """Height of the lowest foot-box corner in every frame. (T,38) -> (T,)."""
    bodies, corners = _foot_corners()
    pos, rot = forward_kinematics(qpos.double(), kinematic_tree(load_character_model()))
    world = pos[:, bodies, None, :] + (rot[:, bodies, None] @ corners[None, ..., None]).squeeze(-1)
    return world[..., 2].amin(dim=(1, 2))


def ground(qpos: np.ndarray) -> np.ndarray:
    """Shift a clip vertically so its lowest foot point over the whole clip is at z = 0."""
    out = qpos.copy()
    out[:, 2] -= float(lowest_foot_points(torch.as_tensor(qpos)).min())
    return out


def check_qpos(qpos: np.ndarray, where: str) -> None:
    if qpos.ndim != 2 or qpos.shape[1] != QPOS_SIZE or not np.isfinite(qpos).all():
        raise PadlError(f"{where}: conversion produced invalid frames")

