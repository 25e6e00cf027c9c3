"""Clip variants, derived when a motion library is built and never stored: the mirror image of a
clip, and the clip turned at a constant rate.

A variant's name is `mirror` or `turn:<rate>` (degrees per second about +z, signed: `turn:+20`
turns left, `turn:-20` right); a dataset entry says which of its clip's variants exist
(`mirror: true`, `turn_rates_deg_s: [...]`), a training config how often each kind is drawn
(`VariantConfig`). A variant shares its base clip's captions and skill latent: "walk forward"
covers walking straight, mirrored and along gentle curves either way.

The turn: the heading turns by `rate x t`; each frame's ground displacement of the root is turned
with it and integrated into a new root path from the clip's first position; the root's rotation
is turned about the vertical; joint angles are kept. A foot planted while the body turns slides
a little (the whole body turns about the root): `stance_foot_speed` measures it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from padl.character.kinematics import forward_kinematics, kinematic_tree
from padl.character.layout import BODY_NAMES, load_character_model
from padl.character.mirror import mirror_qpos
from padl.errors import PadlError
from padl.motion.clip import Clip
from padl.motion.contact import lowest_body_points

SEPARATOR = "@"  # a variant's library id: <clip id>@<variant name>, e.g. walk@mirror, walk@turn:+20
MAX_TURN_RATE = 90.0  # deg/s
CONTACT_HEIGHT = 0.02  # m: a foot whose lowest point is this close to the floor stands on it


@dataclass
class VariantConfig:
    """How often a training run draws each kind of variant (`variants:` in a recipe): a variant's
    weight is its base clip's times this; 0 leaves that kind out of the motion library."""

    mirror: float = 0.0  # weight of a clip's mirror image, relative to the clip's
    turn: float = 0.0  # weight of each of a clip's turn variants, relative to the clip's

    def __post_init__(self):
        for name in ("mirror", "turn"):
            value = getattr(self, name)
            if not (0 <= value < math.inf):
                raise PadlError(f"variants.{name} must be a finite weight >= 0, got {value}")

    def weight(self, variant: str) -> float:
        return self.mirror if variant == "mirror" else self.turn


def turn_name(rate_deg_s: float) -> str:
    return f"turn:{rate_deg_s:+g}"


def entry_variants(mirror: bool, turn_rates_deg_s: list[float]) -> list[str]:
    """The variant names a dataset entry declares, in order: mirror, then each turn rate."""
    return (["mirror"] if mirror else []) + [turn_name(r) for r in turn_rates_deg_s]


def parse_variant(name: str) -> tuple[str, float]:
    """'mirror' -> ('mirror', 0); 'turn:+20' -> ('turn', 20.0)."""
    if name == "mirror":
        return "mirror", 0.0
    kind, sep, rate = name.partition(":")
    try:
        value = float(rate)
    except ValueError:
        value = math.nan
    if kind != "turn" or not sep or not math.isfinite(value) or value == 0 or abs(value) > MAX_TURN_RATE:
        raise PadlError(f"unknown variant {name!r} (mirror, or turn:RATE in deg/s, 0 < |RATE| <= {MAX_TURN_RATE:g})")
    return "turn", value


def turn_qpos(qpos: np.ndarray, fps: float, rate_deg_s: float) -> np.ndarray:
    """(T, 38) poses -> the same motion with its heading turning at `rate_deg_s` (see the module)."""
    q = qpos.astype(np.float64)
    t = np.arange(len(q)) / fps
    angle = np.deg2rad(rate_deg_s) * t  # the heading's extra turn at each frame
    mid = np.concatenate(([0.0], 0.5 * (angle[1:] + angle[:-1])))  # over each frame's step
    step = np.diff(q[:, :2], axis=0, prepend=q[:1, :2])
    c, s = np.cos(mid), np.sin(mid)
    turned_step = np.stack((c * step[:, 0] - s * step[:, 1], s * step[:, 0] + c * step[:, 1]), axis=1)
    out = q.copy()
    out[:, :2] = q[0, :2] + np.cumsum(turned_step, axis=0)
    half = 0.5 * angle  # rotation about z as a quaternion (cos h, 0, 0, sin h), times the root's
    w, x, y, z = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
    ch, sh = np.cos(half), np.sin(half)
    out[:, 3], out[:, 4] = ch * w - sh * z, ch * x - sh * y
    out[:, 5], out[:, 6] = ch * y + sh * x, ch * z + sh * w
    return out.astype(qpos.dtype)


def make_variant(clip: Clip, name: str) -> Clip:
    """The clip's variant `name` (mirror or turn:RATE)."""
    kind, rate = parse_variant(name)
    qpos = mirror_qpos(clip.qpos) if kind == "mirror" else turn_qpos(clip.qpos, clip.fps, rate)
    return Clip(clip.fps, qpos, clip.source)


def stance_foot_speed(qpos: np.ndarray, fps: float) -> float:
    """Mean horizontal speed (m/s) of the feet over the frames they stand on the floor (lowest
    point within CONTACT_HEIGHT): how much a planted foot slides."""
    tree = kinematic_tree(load_character_model())
    pos, rot = forward_kinematics(torch.as_tensor(qpos, dtype=torch.float64), tree)
    feet = [BODY_NAMES.index("right_foot"), BODY_NAMES.index("left_foot")]
    low = lowest_body_points(pos, rot)[:, feet].numpy()
    speed = (pos[1:, feet, :2] - pos[:-1, feet, :2]).norm(dim=-1).numpy() * fps
    stance = (low[1:] < CONTACT_HEIGHT) & (low[:-1] < CONTACT_HEIGHT)
    return float(speed[stance].mean()) if stance.any() else 0.0
