"""Scenes from files: where the blocks stand and where the character starts (`--scene FILE.yaml`).

    blocks:
      - {name: red, colour: red, pos: [3.0, 0.0], size: [0.4, 0.4, 1.0], yaw_deg: 0}
      - {name: blue, pos: [1.5, 0.1]}                 # colour: the name's; size 0.4 x 0.4 x 1.0
    character: {pos: [0.0, 0.0], heading_deg: 0}      # optional; this is the default

`name` is what commands call the block ("the red block"): a colour word the parser knows
(`padl.control.colours`), one per block; `colour` is how it is drawn, one of the scene's block
colours (`padl.sim.scene.BLOCK_COLOURS`). Positions are metres on the floor, sizes full extents.
A scene is refused in one line when a block is unknown, absurd (a side outside 0.1-3 m, farther
than 30 m), overlaps another block, or stands within 0.4 m of the character's start.
Without a file the scene is the default ring: the five blocks 3 m around the character.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from padl.config import read_yaml
from padl.errors import PadlError
from padl.sim.scene import BLOCK_COLOURS, BlockConfig, ring_layout

RING_COLOURS = ("red", "green", "blue", "orange", "purple")
MIN_SIDE, MAX_SIDE = 0.1, 3.0  # m
MAX_REACH = 30.0  # m from the origin
CHARACTER_CLEARANCE = 0.4  # m: no block within this of the character's start
MAX_BLOCKS = 12
BLOCK_KEYS = {"name", "colour", "pos", "size", "yaw_deg"}


@dataclass
class Scene:
    """The blocks and the character's start (position on the floor, heading in degrees)."""

    blocks: list[BlockConfig]
    start_xy: tuple[float, float] = (0.0, 0.0)
    heading_deg: float = 0.0

    @property
    def names(self) -> list[str]:
        return [b.label for b in self.blocks]


def shipped_scenes() -> dict[str, Path]:
    """The scene files padl ships (`padl/data/scenes/*.yaml`), by name (the file's stem)."""
    from importlib import resources

    folder = Path(str(resources.files("padl.data") / "scenes"))
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


START_JITTER_M = 0.3  # m: how far a seed moves the character's start on the floor (at most, each axis)
START_JITTER_DEG = 20.0  # degrees: how far it turns it (at most)


def perturbed_starts(scene: Scene, episodes: int, seed: int, jitter_m: float = START_JITTER_M,
                     jitter_deg: float = START_JITTER_DEG) -> tuple[Tensor, Tensor]:
    """(episodes, 2) start positions and (episodes,) headings (radians) around the scene's start,
    each moved by up to `jitter_m` along x and y and turned by up to `jitter_deg`, drawn from `seed`."""
    gen = torch.Generator().manual_seed(seed)
    shift = 2 * torch.rand(episodes, 2, generator=gen, dtype=torch.float64) - 1
    turn = 2 * torch.rand(episodes, generator=gen, dtype=torch.float64) - 1
    xy = torch.tensor(scene.start_xy, dtype=torch.float64) + jitter_m * shift
    return xy, math.radians(scene.heading_deg) + math.radians(jitter_deg) * turn


def seeded_scene(scene: Scene, seed: int) -> Scene:
    """The scene `padl play --scene FILE --seed S` plays: seed 0 the file as written, any other
    the character's start moved and turned by `perturbed_starts`'s draw for that seed."""
    if seed == 0:
        return scene
    xy, heading = perturbed_starts(scene, 1, seed)
    return Scene(scene.blocks, (float(xy[0, 0]), float(xy[0, 1])), math.degrees(float(heading[0])))


def ring_scene(start_angle: float = 0.0) -> Scene:
    """The default scene: the five blocks on a 3 m ring rotated by `start_angle` (radians)."""
    return Scene(ring_layout(list(RING_COLOURS), radius=3.0, start_angle=start_angle))


def _numbers(value, count: int, where: str) -> tuple[float, ...]:
    ok = isinstance(value, list) and len(value) == count and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok:
        raise PadlError(f"{where} must be a list of {count} finite numbers")
    return tuple(float(v) for v in value)


def _corners(block: BlockConfig) -> np.ndarray:
    """(4, 2) the block's footprint corners on the floor."""
    hx, hy = 0.5 * block.size[0], 0.5 * block.size[1]
    a = math.radians(block.yaw_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ rot.T + np.array(block.position)


def footprints_overlap(a: BlockConfig, b: BlockConfig) -> bool:
    """Whether two blocks' footprints (rotated rectangles) overlap: no separating axis among their edges."""
    ca, cb = _corners(a), _corners(b)
    for corners in (ca, cb):
        for k in range(2):
            edge = corners[k + 1] - corners[k]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = ca @ axis, cb @ axis
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def distance_to_footprint(block: BlockConfig, xy: tuple[float, float]) -> float:
    """Distance (m) from a floor point to the block's footprint (0 inside it)."""
    a = math.radians(block.yaw_deg)
    d = np.array(xy) - np.array(block.position)
    local = np.array([math.cos(a) * d[0] + math.sin(a) * d[1], -math.sin(a) * d[0] + math.cos(a) * d[1]])
    outside = np.maximum(np.abs(local) - 0.5 * np.array(block.size[:2]), 0.0)
    return float(np.linalg.norm(outside))


def parse_scene(raw, where: str = "scene") -> Scene:
    """Check a whole scene (the YAML mapping) and build it."""
    from padl.control.colours import colour_table

    if not isinstance(raw, dict) or not set(raw) <= {"blocks", "character"}:
        raise PadlError(f"{where}: a scene is a mapping of blocks (a list) and character")
    items = raw.get("blocks")
    if not isinstance(items, list) or not 1 <= len(items) <= MAX_BLOCKS:
        raise PadlError(f"{where}: blocks must be a list of 1 to {MAX_BLOCKS} blocks")
    known, blocks = colour_table(), []
    for i, item in enumerate(items):
        here = f"{where}: block {i}"
        if not isinstance(item, dict) or not set(item) <= BLOCK_KEYS or "pos" not in item:
            raise PadlError(f"{here} is a mapping of {', '.join(sorted(BLOCK_KEYS))} (pos required)")
        name = item.get("name", item.get("colour"))
        if not isinstance(name, str) or name not in known:
            raise PadlError(f"{here}: name {name!r} is not a colour word the parser knows (e.g. red, teal, yellow)")
        colour = item.get("colour", name)
        if colour not in BLOCK_COLOURS:
            raise PadlError(f"{here}: unknown colour {colour!r} (known: {', '.join(BLOCK_COLOURS)})")
        pos = _numbers(item["pos"], 2, f"{here}: pos")
        size = _numbers(item.get("size", [0.4, 0.4, 1.0]), 3, f"{here}: size")
        yaw = _numbers([item.get("yaw_deg", 0.0)], 1, f"{here}: yaw_deg")[0]
        if not all(MIN_SIDE <= s <= MAX_SIDE for s in size):
            raise PadlError(f"{here}: size {list(size)} m: each side must be {MIN_SIDE:g}-{MAX_SIDE:g} m")
        if math.hypot(*pos) > MAX_REACH:
            raise PadlError(f"{here}: pos {list(pos)} is more than {MAX_REACH:g} m from the origin")
        blocks.append(BlockConfig(colour, pos, size, name=name, yaw_deg=yaw))
    names = [b.label for b in blocks]
    for name in names:
        if names.count(name) > 1:
            raise PadlError(f"{where}: two blocks are named {name!r}")
    character = raw.get("character", {})
    if not isinstance(character, dict) or not set(character) <= {"pos", "heading_deg"}:
        raise PadlError(f"{where}: character is a mapping of pos and heading_deg")
    start = _numbers(character.get("pos", [0.0, 0.0]), 2, f"{where}: character pos")
    heading = _numbers([character.get("heading_deg", 0.0)], 1, f"{where}: character heading_deg")[0]
    for i, a in enumerate(blocks):
        for b in blocks[i + 1:]:
            if footprints_overlap(a, b):
                raise PadlError(f"{where}: blocks {a.label!r} and {b.label!r} overlap")
        if distance_to_footprint(a, start) < CHARACTER_CLEARANCE:
            raise PadlError(f"{where}: block {a.label!r} stands within {CHARACTER_CLEARANCE:g} m of the character's start")
    return Scene(blocks, start, heading)


def load_scene(path: Path) -> Scene:
    """A scene file, checked (`parse_scene`)."""
    path = Path(path)
    if not path.is_file():
        raise PadlError(f"{path}: no such scene file")
    return parse_scene(read_yaml(path, "scene"), str(path))
