"""Does a facing policy turn? Final heading error per target angle from a standing start.

    python benchmarks/facing_turn.py RUN_DIR [RUN_DIR ...] [--step-deg 15] [--seconds 10] [--clip walk ...]

One environment per target direction, at -180, -180 + step, ..., 180 - step degrees
from the character's starting heading (standing starts, the policy's mean action; the
simulation is deterministic, so one episode per angle). Prints one JSON line per run:
`success` (share of angles whose heading error is under 15 degrees at the end, the
`padl eval task` rule over a uniform grid of targets instead of random ones),
`mean_final_error_deg`, `mean_turn_deg` (initial minus final heading error: how far it
turned toward the target), `falls`, `clips` (`--clip`, repeatable: the skills z come
from only these clips; otherwise from all the dataset's, by weight), and `per_angle` (target angle -> [final error,
smallest error during the episode, fell]). A policy that does not turn has
mean_turn_deg ~ 0 and succeeds only where the target lies within 15 degrees of its start.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.character.rotations import heading_angle
from padl.errors import PadlError, exit_with_error
from padl.rl.evaluate import open_trained_run


@torch.no_grad()
def facing_turn(run: Path, step_deg: float, seconds: float, clips: list[str] | None = None) -> dict:
    angles = torch.arange(-180.0, 180.0, step_deg)
    n = len(angles)
    sim, env, trainer = open_trained_run(run, n, seed=0, rsi_prob=0.0)
    with sim:
        if trainer.cfg.task != "facing":
            raise PadlError(f"{run}: a {trainer.cfg.task} policy, not a facing one")
        if clips:
            env.library.sample_only(clips)
            env.reset()
        state = sim.get_state()
        target = heading_angle(state.root_quat).double() + torch.deg2rad(angles.double())
        env.task.target[:] = torch.stack((torch.cos(target), torch.sin(target)), dim=-1).float()
        obs = env.observation()
        initial = env.task.heading_error_deg(state)
        final, best = initial.clone(), initial.clone()
        fell = torch.zeros(n, dtype=torch.bool)
        for _ in range(min(round(seconds / sim.control_dt), env.max_steps - 1)):
            step = env.step(trainer.policy.distribution(trainer.obs_norm(obs)).mean)
            err = env.task.heading_error_deg(step.state)
            live = ~fell
            final = torch.where(live, err, final)
            best = torch.where(live, torch.minimum(best, err), best)
            fell |= step.terminated
            obs = step.obs
    return {
        "run": str(run),
        "success": round(float((final < 15.0).double().mean()), 4),
        "mean_final_error_deg": round(float(final.mean()), 2),
        "mean_turn_deg": round(float((initial - final).mean()), 2),
        "falls": int(fell.sum()),
        "clips": clips or "all",
        "per_angle": {f"{a:g}": [round(float(f), 1), round(float(b), 1), bool(x)]
                      for a, f, b, x in zip(angles.tolist(), final, best, fell)},
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--step-deg", type=float, default=15.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--clip", action="append", default=None, help="skill clip (repeatable)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    try:
        for run in args.runs:
            print(json.dumps(facing_turn(run, args.step_deg, args.seconds, args.clip)), flush=True)
    except PadlError as exc:
        exit_with_error(exc)


if __name__ == "__main__":
    main()
