"""Kinematic playback of clips: videos with a following camera, and filmstrips."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from padl.errors import PadlError
from padl.motion.clip import Clip
from padl.viz.render import RenderConfig, render_qpos


def frame_qpos(model, clip: Clip, k: int) -> np.ndarray:
    """The full model qpos (objects at rest) with the character at clip frame k."""
    q = model.qpos0.copy()
    q[: clip.qpos.shape[1]] = clip.qpos[k]
    return q


def clip_frames(clip: Clip, model, fps: float | None = None) -> Iterator[np.ndarray]:
    """Full-model qpos for each video frame of a clip (nearest clip frame at the video rate)."""
    fps = fps or clip.fps
    count = max(1, int(round(clip.duration * fps)) + 1)
    for i in range(count):
        yield frame_qpos(model, clip, min(clip.num_frames - 1, int(round(i / fps * clip.fps))))


def render_clip_video(clip: Clip, model, out: Path, config: RenderConfig) -> int:
    from padl.viz.render import write_video

    return write_video(render_qpos(model, clip_frames(clip, model), config), out, clip.fps)


def render_filmstrip(clip: Clip, model, out: Path, config: RenderConfig, count: int = 6) -> None:
    """`count` evenly spaced frames side by side, written atomically as a PNG."""
    import imageio.v2 as imageio

    if out.suffix.lower() != ".png":
        raise PadlError(f"--filmstrip must end in .png, got {out.name!r}")
    picks = np.linspace(0, clip.num_frames - 1, count).round().astype(int)
    qs = [frame_qpos(model, clip, int(k)) for k in picks]
    strip = np.concatenate(list(render_qpos(model, qs, config)), axis=1)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial.png")
    try:
        imageio.imwrite(tmp, strip)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
