"""The character's left-right mirror: a pose reflected about its sagittal plane (y -> -y).

The skeleton is left-right symmetric (mirrored body offsets, the same hinge axes on both sides),
so the reflection of a pose is another pose of the same character: the root's position has y
negated and its rotation R becomes M R M (M = diag(1, -1, 1); as a quaternion (w, -x, y, -z));
every hinge takes its counterpart's angle (right <-> left; the abdomen and neck their own), with
the sign of its roll (x) and yaw (z) hinges flipped and pitch (y, the elbows and knees) kept.

The right wrist (right_hand x, y, z) has no counterpart: the left hand is rigid on the shield
forearm. Rule: the wrist keeps its own angles, reflected like every other hinge (roll and yaw
negated), so that mirroring is its own inverse; the mirrored sword hand turns as the original's
would seen in a mirror. The props are not mirrored (the sword stays in the right hand, the
shield on the left forearm), so only the skeleton's bodies reflect exactly.

Velocities follow the same rule: the root's linear velocity (world frame) has y negated, its
angular velocity (a pseudo-vector, MuJoCo's body frame) becomes (-wx, wy, -wz).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from padl.character.layout import BODY_NAMES, QPOS_SIZE, hinge_names

PROPS = ("sword", "shield")  # bodies with no mirrored counterpart on the character


def _swap_side(name: str) -> str:
    if name.startswith("right_"):
        return "left_" + name[len("right_"):]
    if name.startswith("left_"):
        return "right_" + name[len("left_"):]
    return name


@lru_cache(maxsize=1)
def hinge_mirror_map() -> tuple[np.ndarray, np.ndarray]:
    """(31,) source hinge of each mirrored hinge and (31,) its sign: mirrored[i] = sign[i] * q[src[i]]."""
    names = hinge_names()
    src, sign = [], []
    for name in names:
        other = _swap_side(name)
        src.append(names.index(other) if other in names else names.index(name))
        sign.append(-1.0 if name.endswith(("_x", "_z")) else 1.0)
    return np.array(src), np.array(sign)


def body_mirror_map() -> np.ndarray:
    """(17,) the body each body's mirror image is (right <-> left; the props and the midline
    bodies map to themselves)."""
    return np.array([BODY_NAMES.index(_swap_side(b)) if _swap_side(b) in BODY_NAMES else i
                     for i, b in enumerate(BODY_NAMES)])


def _like(x, values: np.ndarray):
    """`values` as an array of `x`'s kind (a torch tensor on its device and dtype, or numpy)."""
    if isinstance(x, np.ndarray):
        return values.astype(x.dtype) if values.dtype.kind == "f" else values
    import torch

    dtype = x.dtype if values.dtype.kind == "f" else torch.long
    return torch.as_tensor(values, dtype=dtype, device=x.device)


def _mirror(x, root_signs: np.ndarray, hinge_start: int):
    src, sign = hinge_mirror_map()
    out = x * _like(x, np.concatenate((root_signs, np.zeros(len(src)))))
    hinges = x[..., hinge_start + _like(x, src)] * _like(x, sign)
    if isinstance(x, np.ndarray):
        out[..., hinge_start:] = hinges
        return out
    import torch

    return torch.cat((out[..., :hinge_start], hinges), dim=-1)


def mirror_qpos(qpos):
    """(..., 38) poses -> their mirror images (numpy or torch, any leading shape)."""
    if qpos.shape[-1] != QPOS_SIZE:
        raise ValueError(f"qpos must have {QPOS_SIZE} columns, got {qpos.shape[-1]}")
    return _mirror(qpos, np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0, -1.0]), 7)


def mirror_qvel(qvel):
    """(..., 37) velocities -> those of the mirrored motion (numpy or torch, any leading shape)."""
    if qvel.shape[-1] != QPOS_SIZE - 1:
        raise ValueError(f"qvel must have {QPOS_SIZE - 1} columns, got {qvel.shape[-1]}")
    return _mirror(qvel, np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0]), 6)


def mirror_hinges(x):
    """(..., 31) per-hinge values (angles, rates, or the policy's actions, which are laid out
    like the hinges) -> those of the mirrored motion: each hinge takes its counterpart's value,
    roll and yaw negated. An action mirrors like a hinge angle because the action mapping is
    symmetric: a 3-DoF joint's exponential map v reflects to (-vx, vy, -vz) at the same scale
    (its counterpart's ranges are mirrored), a 1-DoF joint (pitch) keeps its value."""
    src, sign = hinge_mirror_map()
    return x[..., _like(x, src)] * _like(x, sign)


def mirror_vectors(v):
    """(..., 3) world or heading-frame vectors (positions, linear velocities) -> reflected (y -> -y)."""
    return v * _like(v, np.array([1.0, -1.0, 1.0]))


def mirror_pseudovectors(w):
    """(..., 3) angular velocities -> those of the reflected motion: (-wx, wy, -wz) (a reflection
    negates an axial vector's reflected image; in a body frame the rule is the same)."""
    return w * _like(w, np.array([-1.0, 1.0, -1.0]))


def mirror_quats(q):
    """(..., 4) rotations (w, x, y, z) -> M R M, M = diag(1, -1, 1): (w, -x, y, -z)."""
    return q * _like(q, np.array([1.0, -1.0, 1.0, -1.0]))
