"""Routing measured: episodes on a scene file from perturbed starts, with and without routing.

Every episode starts from the scene's character start moved by up to `jitter_m` on the floor
and turned by up to `jitter_deg` (drawn from `seed`), and runs a location command ("go to the
X block") or a strike command ("knock over the X block") at the named block for `seconds`. An
episode *arrives* when the pelvis comes within 1 m of the target (the location task's success)
or, for the strike, when the target is knocked over (its success), and *touches* a block other
than the target when that block moves more than 2 cm or tilts more than 3 degrees; it succeeds
when it arrives before touching any.
All episodes run side by side, one simulated character each.
"""

from __future__ import annotations

from pathlib import Path

import torch

from padl.control.controller import Controller, task_towards
from padl.control.parser import CommandParser
from padl.control.scene_file import START_JITTER_DEG, START_JITTER_M, Scene, perturbed_starts
from padl.rl.policy import load_policy
from padl.sim import SceneConfig, SimConfig, make_simulator

MOVED_M = 0.02
TILTED_DEG = 3.0


COMMANDS = {"location": "go to the {} block", "strike": "knock over the {} block"}


def evaluate_routing(scene: Scene, target: str, policies_dir: Path, routing: bool, episodes: int = 16, seed: int = 0,
                     seconds: float = 10.0, skill: str = "walk forward", jitter_m: float = START_JITTER_M,
                     jitter_deg: float = START_JITTER_DEG, embedding: Path | None = None, task: str = "location",
                     approach: bool = True) -> dict:
    """-> {"episodes", "success", "touched", "routing", "task", "approach"}: counts over the
    episodes (touched: at any time). `approach`: the controller's approach point after a detour
    (`padl.control.controller.APPROACH_M`, the strike's)."""
    from padl.character.layout import QPOS_SIZE
    from padl.control.parser import make_backend
    from padl.control.play import standing_qpos
    from padl.embedding.space import SkillSpace
    from padl.errors import PadlError

    if task not in COMMANDS:
        raise PadlError(f"routing is measured for {' and '.join(COMMANDS)}, not {task!r}")
    space = SkillSpace.load(embedding)
    policies = {task: load_policy(Path(policies_dir) / task)}
    parser = CommandParser(scene.names, make_backend("minilm", space.text_encoder))
    sim = make_simulator(SimConfig(num_envs=episodes, threads=0), SceneConfig(blocks=scene.blocks))
    with sim:
        qpos = standing_qpos(*perturbed_starts(scene, episodes, seed, jitter_m, jitter_deg))
        sim.reset(torch.arange(episodes), qpos, torch.zeros(episodes, QPOS_SIZE - 1, dtype=torch.float64))
        controller = Controller(sim, policies, parser, space, routing=routing, approach=approach)
        controller.set_commands(COMMANDS[task].format(target), skill)
        k = sim.object_names.index(target)
        start = sim.get_state()
        others = [i for i in range(sim.num_objects) if i != k]
        arrived = torch.zeros(episodes, dtype=torch.bool)
        touched = torch.zeros(episodes, dtype=torch.bool)
        for _ in range(max(1, round(seconds / sim.control_dt))):
            state = controller.step().state
            goal, view = task_towards(task, state, k)  # the task's own success test, as `padl play` reads it
            arrived |= goal.success(view) & ~touched  # arriving counts only before any touch
            moved = (state.object_pos[:, others, :2] - start.object_pos[:, others, :2]).norm(dim=-1) > MOVED_M
            dot = (state.object_quat[:, others] * start.object_quat[:, others]).sum(-1).abs().clamp(max=1.0)
            tilted = 2 * torch.rad2deg(torch.acos(dot)) > TILTED_DEG
            touched |= (moved | tilted).any(dim=-1)
    return {"episodes": episodes, "success": int(arrived.sum()), "touched": int(touched.sum()), "routing": routing,
            "task": task, "approach": approach}

