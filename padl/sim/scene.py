"""The scene: the character's model plus free-standing coloured target blocks.

Blocks are added programmatically with MjSpec so every environment of a
simulator shares one compiled model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from padl.character.layout import mjcf_path
from padl.errors import PadlError

BLOCK_COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.12, 0.10),
    "green": (0.15, 0.65, 0.20),
    "blue": (0.12, 0.30, 0.90),
    "orange": (1.00, 0.55, 0.05),
    "purple": (0.55, 0.20, 0.75),
}


@dataclass
class BlockConfig:
    """One target block. `position` is the (x, y) of its centre on the floor, metres."""

    colour: str
    position: tuple[float, float] = (2.0, 0.0)
    size: tuple[float, float, float] = (0.4, 0.4, 1.0)  # full extents, metres
    mass: float = 5.0  # kg: light enough for the character to topple
    name: str | None = None  # what commands and the simulator call it (None: its colour)
    yaw_deg: float = 0.0  # its turn about the vertical

    @property
    def label(self) -> str:
        return self.name if self.name is not None else self.colour


@dataclass
class SceneConfig:
    """Floor, character and blocks. `weld_root` pins the pelvis to the world (tests, debugging)."""

    blocks: list[BlockConfig] = field(default_factory=list)
    weld_root: bool = False


def ring_layout(colours: list[str], radius: float = 3.0, start_angle: float = 0.0) -> list[BlockConfig]:
    """Blocks evenly spaced on a circle around the origin."""
    angles = start_angle + 2.0 * np.pi * np.arange(len(colours)) / max(len(colours), 1)
    return [
        BlockConfig(c, (float(radius * np.cos(a)), float(radius * np.sin(a))))
        for c, a in zip(colours, angles)
    ]


def block_body_name(colour: str) -> str:
    return f"block_{colour}"


def build_scene_model(scene: SceneConfig, mjx_compatible: bool = False) -> mujoco.MjModel:
    """Compile the character MJCF plus the scene's blocks into one model. `mjx_compatible`:
    the same dynamics in a form MJX's JAX implementation accepts (`make_mjx_compatible`)."""
    spec = mujoco.MjSpec.from_file(str(mjcf_path()))
    if mjx_compatible:
        make_mjx_compatible(spec)
    seen: set[str] = set()
    for block in scene.blocks:
        if block.colour not in BLOCK_COLOURS:
            raise PadlError(f"unknown block colour {block.colour!r} (known: {', '.join(BLOCK_COLOURS)})")
        if block.label in seen:
            raise PadlError(f"two blocks share the {'colour' if block.name is None else 'name'} {block.label!r}")
        if min(block.size) <= 0 or block.mass <= 0:
            raise PadlError(f"block {block.label!r} needs a positive size and mass")
        seen.add(block.label)
        half = [0.5 * s for s in block.size]
        yaw = np.deg2rad(block.yaw_deg)
        body = spec.worldbody.add_body(
            name=block_body_name(block.label), pos=[block.position[0], block.position[1], half[2]],
            quat=[float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))],
        )
        body.add_freejoint(name=block_body_name(block.label))
        body.add_geom(
            name=block_body_name(block.label),
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            rgba=[*BLOCK_COLOURS[block.colour], 1.0],
            mass=block.mass,
            friction=[0.8, 0.005, 0.0001],
            contype=1,
            conaffinity=3,  # bit 2: the sword and shield hit blocks too
        )
    if scene.weld_root:
        spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1="pelvis", objtype=mujoco.mjtObj.mjOBJ_BODY)
    return spec.compile()


HULL_SIDES = 16  # sides of the prism that stands in for a cylinder's collision shape


def make_mjx_compatible(spec: mujoco.MjSpec) -> None:
    """Edit `spec` in place into what MJX's JAX implementation accepts, with the same masses,
    inertias and joints: its contact sensors go (the backend reads floor contacts from the
    contact data instead), and every cylinder stops colliding and gets a massless convex prism
    of `HULL_SIDES` sides in its place for collisions (MJX has no cylinder-box collision; the
    shield is a cylinder and the blocks are boxes). Call before adding the blocks."""
    resolved = spec.compile()  # geom orientations as the compiler resolves them (the MJCF may give Euler angles)
    for sensor in list(spec.sensors):
        spec.delete(sensor)
    for geom in list(spec.geoms):
        if geom.type != mujoco.mjtGeom.mjGEOM_CYLINDER or not (geom.contype or geom.conaffinity):
            continue
        radius, half = geom.size[0], geom.size[1]
        angle = np.linspace(0.0, 2.0 * np.pi, HULL_SIDES, endpoint=False)
        ring = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
        verts = np.concatenate([np.column_stack([ring, np.full(HULL_SIDES, z)]) for z in (-half, half)])
        name = f"{geom.name}_hull"
        spec.add_mesh(name=name, uservert=verts.reshape(-1).tolist())
        geom.parent.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, pos=resolved.geom(geom.name).pos,
            quat=resolved.geom(geom.name).quat,
            contype=geom.contype, conaffinity=geom.conaffinity, condim=geom.condim, friction=geom.friction,
            mass=0.0, density=0.0, group=3,
        )
        geom.contype, geom.conaffinity = 0, 0
