"""How sharply a location or strike policy turns, each way: its turn response.

Every character first walks toward a point far ahead for `lead_s` (so that it is moving when
the turn starts), then the policy is aimed at a point `distance` metres away at bearing B from
its direction of travel (left positive), fixed on the floor, for `seconds`. Per bearing: the
closest the pelvis came to that point, and when it first came within `reach` of it. A policy
that turns both ways alike reaches the same bearings left and right; the tightest turn it
makes follows from the widest bearing it reaches, as the radius of the circle that leaves
along its heading and passes through the point, distance / (2 sin |B|).
"""

from __future__ import annotations

import math
from pathlib import Path

import torch

from padl.character.layout import QPOS_SIZE
from padl.control.controller import Controller
from padl.control.parser import CommandParser
from padl.control.scene_file import parse_scene
from padl.rl.policy import load_policy
from padl.sim import SceneConfig, SimConfig, make_simulator

BEARINGS_DEG = (-150, -120, -90, -60, -45, -30, -15, 0, 15, 30, 45, 60, 90, 120, 150)
COMMANDS = {"location": "go to the red block", "strike": "knock over the red block"}


class _AimedController(Controller):
    """The controller with each character's target replaced by a point of its own."""

    points: dict[int, tuple[float, float]]

    def route(self, task, obj, state):
        return dict(self.points)


def turn_radius_m(distance: float, bearing_deg: float) -> float:
    """The radius of the circle that leaves along the heading and passes through the point at
    `distance` and `bearing_deg` (inf straight ahead)."""
    s = abs(math.sin(math.radians(bearing_deg)))
    return distance / (2 * s) if s > 1e-9 else math.inf


@torch.no_grad()
def turn_response(policies_dir: Path, task: str = "location", bearings_deg=BEARINGS_DEG, distance: float = 3.0,
                  skill: str = "walk forward", lead_s: float = 2.0, seconds: float = 5.0, reach: float = 1.0,
                  embedding: Path | None = None) -> list[dict]:
    """-> one row per bearing: {"bearing_deg", "closest_m", "reached_s" (None: never within reach),
    "radius_m" (the turn it asks for)}. All bearings run side by side, one character each."""
    from padl.control.parser import make_backend
    from padl.control.play import standing_qpos
    from padl.embedding.space import SkillSpace

    if task not in COMMANDS:
        raise ValueError(f"turn_response measures the location or strike policy, not {task!r}")
    bearings = [float(b) for b in bearings_deg]
    n = len(bearings)
    scene = parse_scene({"blocks": [{"name": "red", "pos": [-20.0, -20.0]}]})  # out of the way: only aimed at
    space = SkillSpace.load(embedding)
    policies = {task: load_policy(Path(policies_dir) / task)}
    parser = CommandParser(scene.names, make_backend("minilm", space.text_encoder))
    with make_simulator(SimConfig(num_envs=n, threads=0), SceneConfig(blocks=scene.blocks)) as sim:
        sim.reset(torch.arange(n), standing_qpos(torch.zeros(n, 2), torch.zeros(n)),
                  torch.zeros(n, QPOS_SIZE - 1, dtype=torch.float64))
        ctl = _AimedController(sim, policies, parser, space, routing=False)
        ctl.set_commands(COMMANDS[task], skill)
        ctl.points = {i: (50.0, 0.0) for i in range(n)}
        lead = max(2, round(lead_s / sim.control_dt))
        half = lead // 2
        path = []
        for _ in range(lead):
            path.append(ctl.step().state.root_pos[:, :2].clone())
        now, before = path[-1], path[half - 1]
        travel = torch.atan2(now[:, 1] - before[:, 1], now[:, 0] - before[:, 0])
        for i, b in enumerate(bearings):
            a = float(travel[i]) + math.radians(b)
            ctl.points[i] = (float(now[i, 0]) + distance * math.cos(a), float(now[i, 1]) + distance * math.sin(a))
        goal = torch.tensor([ctl.points[i] for i in range(n)])
        closest = torch.full((n,), math.inf)
        reached: list[float | None] = [None] * n
        for step in range(max(1, round(seconds / sim.control_dt))):
            d = (ctl.step().state.root_pos[:, :2] - goal).norm(dim=-1)
            closest = torch.minimum(closest, d)
            for i in (d < reach).nonzero()[:, 0].tolist():
                if reached[i] is None:
                    reached[i] = round((step + 1) * sim.control_dt, 3)
    return [{"bearing_deg": b, "closest_m": round(float(c), 3), "reached_s": r, "radius_m": round(turn_radius_m(distance, b), 3)}
            for b, c, r in zip(bearings, closest, reached)]
