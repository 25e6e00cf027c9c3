"""Offscreen rendering of the simulated scene to video files."""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from padl.errors import PadlError

VIDEO_SUFFIXES = (".mp4", ".gif")


@dataclass
class RenderConfig:
    width: int = 480
    height: int = 272
    camera: str = "track"  # the MJCF camera that follows the character


def check_video_path(out: Path) -> None:
    if out.suffix.lower() not in VIDEO_SUFFIXES:
        raise PadlError(f"--out must end in {' or '.join(VIDEO_SUFFIXES)}, got {out.name!r}")
    if out.exists() and out.is_dir():
        raise PadlError(f"--out {out} is a directory")


def render_qpos(model: mujoco.MjModel, qpos_frames: Iterable[np.ndarray], config: RenderConfig) -> Iterator[np.ndarray]:
    """Render one RGB frame (H, W, 3) uint8 per full-model qpos, posed kinematically."""
    if not (16 <= config.width <= model.vis.global_.offwidth and 16 <= config.height <= model.vis.global_.offheight):
        raise PadlError(
            f"frame size must be between 16x16 and {model.vis.global_.offwidth}x{model.vis.global_.offheight}"
        )
    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, height=config.height, width=config.width)
    except Exception as exc:  # no GL context: missing OSMesa/EGL libraries
        raise PadlError(
            f"offscreen rendering is unavailable ({exc}); install libosmesa6 (MUJOCO_GL=osmesa) or use MUJOCO_GL=egl"
        ) from exc
    try:
        for qpos in qpos_frames:
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=config.camera)
            yield renderer.render().copy()
    finally:
        renderer.close()


def write_video(frames: Iterable[np.ndarray], out: Path, fps: float) -> int:
    """Write frames to `out` atomically (a temporary file renamed at the end). Returns the frame count."""
    import imageio.v2 as imageio

    check_video_path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")
    count = 0
    try:
        if out.suffix.lower() == ".mp4":
            writer = imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=16)
        else:
            writer = imageio.get_writer(tmp, mode="I", duration=1000.0 / fps, loop=0)
        with writer:
            for frame in frames:
                writer.append_data(frame)
                count += 1
        if count == 0:
            raise PadlError("no frames to write")
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
    return count
