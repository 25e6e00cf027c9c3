"""A facing policy aimed at a nearby point, second by second (`padl play`'s facing scene).

    python benchmarks/facing_timeline.py RUN_DIR [RUN_DIR ...] [--distance 3] [--episodes 32] [--seed 0] [--clip walk]

Standing starts, the policy's mean action, every episode's target a point
`--distance` m away in a random direction (goal.facing_point_prob = 1), d* re-aimed
at it every step, as `padl play` aims facing at an object. Prints one JSON line per
run with, for each whole second of the episode (1-9 s), over the episodes still up:
`within_15` (share within 15 degrees of d*, the success test), `median_error_deg`,
`median_distance_m` (pelvis to the point) and `median_speed_mps` (pelvis ground speed);
`falls` at the end (session 14).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.errors import PadlError, exit_with_error
from padl.rl.evaluate import follow_clips, open_trained_run


@torch.no_grad()
def facing_timeline(run: Path, distance: float, episodes: int, seed: int, clip: str) -> dict:
    goal = ["facing_point_prob=1", f"min_distance={distance}", f"max_distance={distance}"]
    sim, env, trainer = open_trained_run(run, episodes, seed=seed, rsi_prob=0.0, goal=goal)
    with sim:
        if trainer.cfg.task != "facing":
            raise PadlError(f"{run}: a {trainer.cfg.task} policy, not a facing one")
        env.library.sample_only([clip])
        trainer.obs = env.reset()
        per_second = {}
        per = round(1.0 / sim.control_dt)
        # the episode's last step restarts it: stop before
        for i, (step, up, *_) in enumerate(follow_clips(env, trainer, 10 * per - 1, zero_action=False), start=1):
            if i % per == 0 and up.any():
                st = step.state
                err = env.task.heading_error_deg(st)[up]
                dist = (env.task.point - st.root_pos[:, :2]).norm(dim=-1)[up]
                per_second[i // per] = {
                    "within_15": round(float((err < 15.0).double().mean()), 4),
                    "median_error_deg": round(float(err.median()), 1),
                    "median_distance_m": round(float(dist.median()), 2),
                    "median_speed_mps": round(float(st.root_lin_vel[:, :2].norm(dim=-1)[up].median()), 2)}
    return {"run": str(run), "clip": clip, "distance_m": distance, "episodes": episodes, "seed": seed,
            "falls": round(float((~up).double().mean()), 4), "per_second": per_second}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--distance", type=float, default=3.0)
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--clip", default="walk")
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        for run in args.runs:
            print(json.dumps(facing_timeline(run, args.distance, args.episodes, args.seed, args.clip)), flush=True)
    except PadlError as exc:
        exit_with_error(exc)


if __name__ == "__main__":
    main()
