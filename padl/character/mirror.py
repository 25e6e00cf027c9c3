"""Left-right mirroring of the character: states, observations and actions.

The reflection is y -> -y in the character's heading frame (x forward, z up).
Under it a position or velocity flips its y component; an angular velocity or an
exponential map (a pseudo-vector) flips x and z; a rotation matrix R becomes
M R M (M = diag(1, -1, 1)), so a (tangent, normal) pair flips the y of each, and
hinge angles about x and z change sign while those about y keep theirs. Every
left part trades places with its right twin.

The humanoid is symmetric except for its props: the right hand has a 3-DoF
wrist (holding the sword) that the left lacks, and the sword tip's key point has
no twin. Those map onto themselves (the wrist's hinges mirrored in place) and the
sword tip trades places with the shield's centre: the mirror of such a state is
not one the character can reach exactly. `exact_obs_mask` marks the observation
entries the mirror does predict exactly.

Every map is a permutation with signs: mirrored[..., i] = sign[i] * x[..., perm[i]].
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.layout import JOINT_GROUPS, KEY_POINTS

TAN_NORM_SIGN = (1.0, -1.0, 1.0, 1.0, -1.0, 1.0)  # (tangent, normal): the y of each
VECTOR_SIGN = (1.0, -1.0, 1.0)  # positions and linear velocities
PSEUDO_SIGN = (-1.0, 1.0, -1.0)  # angular velocities, exponential maps
HINGE_AXIS_SIGN = {"x": -1.0, "y": 1.0, "z": -1.0}


def _twin(name: str) -> str:
    for a, b in (("right_", "left_"), ("left_", "right_")):
        if name.startswith(a):
            return b + name[len(a):]
    return name


@dataclass(frozen=True)
class SignedPermutation:
    perm: Tensor  # (D,) long
    sign: Tensor  # (D,) float

    def __call__(self, x: Tensor) -> Tensor:
        return x[..., self.perm] * self.sign.to(x.dtype)

    @staticmethod
    def concat(*parts: "SignedPermutation") -> "SignedPermutation":
        perms, offset = [], 0
        for p in parts:
            perms.append(p.perm + offset)
            offset += p.perm.numel()
        return SignedPermutation(torch.cat(perms), torch.cat([p.sign for p in parts]))

    @staticmethod
    def blocks(signs: tuple[float, ...], order: list[int]) -> "SignedPermutation":
        """Blocks of len(signs) entries: block i takes block order[i], with these signs."""
        k = len(signs)
        perm = torch.tensor([order[i] * k + j for i in range(len(order)) for j in range(k)], dtype=torch.long)
        return SignedPermutation(perm, torch.tensor(signs * len(order), dtype=torch.float32))

    @staticmethod
    def signs(signs: tuple[float, ...]) -> "SignedPermutation":
        return SignedPermutation(torch.arange(len(signs)), torch.tensor(signs, dtype=torch.float32))


def _twin_index(names: list[str]) -> list[int]:
    """For each name, the index of its twin (itself where it has none)."""
    return [names.index(_twin(n)) if _twin(n) in names else i for i, n in enumerate(names)]


def hinge_mirror() -> SignedPermutation:
    """The 31 hinges (qpos order = action order): twins swap, x and z hinges change sign; the
    1-DoF joints are hinges about y. Actions mirror the same way (a 3-DoF joint's action is an
    exponential map: a pseudo-vector, whose x and z flip)."""
    names, axes = [], []
    for joint, _, n in JOINT_GROUPS:
        for axis in ("xyz" if n == 3 else "y"):
            names.append(f"{joint}_{axis}")
            axes.append(axis)
    perm = _twin_index(names)
    return SignedPermutation(torch.tensor(perm, dtype=torch.long),
                             torch.tensor([HINGE_AXIS_SIGN[axes[i]] for i in range(len(names))]))


def key_point_order() -> list[int]:
    """Twin of each key point (KEY_POINTS order); the sword tip and the shield trade places."""
    names = [b for b, _ in KEY_POINTS]
    order = _twin_index(names)
    if "sword" in names and "shield" in names:
        s, h = names.index("sword"), names.index("shield")
        order[s], order[h] = h, s
    return order


def observation_mirror() -> SignedPermutation:
    """The 140-D character observation (padl.env.observations' layout)."""
    joints = [j for j, _, _ in JOINT_GROUPS]
    return SignedPermutation.concat(
        SignedPermutation.signs((1.0,)),  # root height
        SignedPermutation.signs(TAN_NORM_SIGN),  # root rotation
        SignedPermutation.signs(VECTOR_SIGN),  # root linear velocity
        SignedPermutation.signs(PSEUDO_SIGN),  # root angular velocity
        SignedPermutation.blocks(TAN_NORM_SIGN, _twin_index(joints)),  # joint rotations
        hinge_mirror(),  # hinge velocities
        SignedPermutation.blocks(VECTOR_SIGN, key_point_order()),  # key points
    )


def exact_obs_mask() -> Tensor:
    """(140,) bool: the observation entries whose mirror is exact (not the right wrist's
    rotation and velocities, nor the sword tip's and shield's key points)."""
    mask = torch.ones(140, dtype=torch.bool)
    joints = [j for j, _, _ in JOINT_GROUPS]
    wrist = joints.index("right_hand")
    mask[13 + 6 * wrist: 13 + 6 * wrist + 6] = False
    start = 0
    for joint, _, n in JOINT_GROUPS:
        if joint == "right_hand":
            mask[91 + start: 91 + start + n] = False
        start += n
    names = [b for b, _ in KEY_POINTS]
    for b in ("sword", "shield"):
        i = names.index(b)
        mask[122 + 3 * i: 122 + 3 * i + 3] = False
    return mask


def mirror_root_and_hinges(qpos: Tensor, qvel: Tensor) -> tuple[Tensor, Tensor]:
    """A simulator state (N, 7 + 31) / (N, 6 + 31) mirrored about the world's x-z plane:
    root position y and linear velocity y flip, the root quaternion (w, x, y, z) becomes
    (w, -x, y, -z), the root's angular velocity flips x and z, the hinges mirror."""
    h = hinge_mirror()
    root_pos = qpos[:, :3] * qpos.new_tensor(VECTOR_SIGN)
    root_quat = qpos[:, 3:7] * qpos.new_tensor((1.0, -1.0, 1.0, -1.0))
    lin = qvel[:, :3] * qvel.new_tensor(VECTOR_SIGN)
    ang = qvel[:, 3:6] * qvel.new_tensor(PSEUDO_SIGN)
    return (torch.cat((root_pos, root_quat, h(qpos[:, 7:])), dim=-1),
            torch.cat((lin, ang, h(qvel[:, 6:])), dim=-1))
