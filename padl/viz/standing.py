"""The foundation demo: the character held at its default pose by PD control, on video."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.errors import PadlError
from padl.sim import SceneConfig, SimConfig, make_simulator
from padl.sim.scene import ring_layout
from padl.viz.render import RenderConfig, check_video_path, render_qpos, write_video


def standing_qpos_frames(seconds: float, scene: SceneConfig) -> tuple[object, Iterator[np.ndarray], int, float]:
    """Simulate one character holding its default pose; yields the full qpos once per control step."""
    sim = make_simulator(SimConfig(num_envs=1, threads=1), scene)
    steps = max(1, round(seconds / sim.control_dt))
    targets = torch.zeros(1, sim.layout.num_dofs)

    def frames() -> Iterator[np.ndarray]:
        try:
            sim.reset(torch.tensor([0]), torch.as_tensor(default_qpos())[None], torch.zeros(1, QPOS_SIZE - 1))
            yield sim.full_qpos(0)
            for _ in tqdm(range(steps - 1), desc="render", unit="frame", leave=False):
                sim.step(targets)
                yield sim.full_qpos(0)
        finally:
            sim.close()

    return sim.model, frames(), steps, 1.0 / sim.control_dt


def render_standing(out: Path, seconds: float, config: RenderConfig | None = None) -> dict:
    """Render `seconds` of the standing character among the five coloured blocks to `out`."""
    if not (0 < seconds <= 600):
        raise PadlError("--seconds must be in (0, 600]")
    check_video_path(out)
    config = config or RenderConfig()
    scene = SceneConfig(blocks=ring_layout(["red", "green", "blue", "orange", "purple"], radius=2.5, start_angle=-0.157))
    model, qpos_frames, steps, fps = standing_qpos_frames(seconds, scene)
    count = write_video(render_qpos(model, qpos_frames, config), out, fps)
    return {"out": str(out.resolve()), "frames": count, "fps": fps, "seconds": count / fps,
            "width": config.width, "height": config.height}
