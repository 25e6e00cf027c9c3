"""Does a skill policy follow its clip? Pose error against the reference after
reference-state starts.

    python benchmarks/imitation_error.py RUN_DIR [RUN_DIR ...] [--seconds 1] [--num-envs 64] [--seed 0] [--per-clip]

Every episode starts from a random state of its clip (rsi_prob = 1). Each run's
policy (mean action) and, as the baseline, the zero action (the default pose held
by PD) drive the character for `--seconds`; at every control step the RMS over the
31 hinges of (angle - the clip's angle at the same phase) is taken for the episodes
still up (and, for clips that do not loop, still inside the clip). Prints one JSON
line per run and controller: mean RMS hinge error (rad), mean root-height error (m),
and the fraction of episodes still up at the end; `--per-clip` adds both per clip
(`per_clip`: clip name -> [episodes, still up, RMS hinge error]).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.rl.evaluate import follow_clips, open_trained_run


@torch.no_grad()
def pose_error(run: Path, seconds: float, num_envs: int, seed: int, zero_action: bool, per_clip: bool = False) -> dict:
    sim, env, trainer = open_trained_run(run, num_envs, seed, rsi_prob=1.0)
    with sim:
        first_clip = env.clips.clone()
        up = torch.ones(num_envs, dtype=torch.bool)  # (follow_clips's own from the first step on)
        # per environment: sums of the RMS hinge error and root-height error, and steps counted
        hinge, height, count = (torch.zeros(num_envs, dtype=torch.float64) for _ in range(3))
        for step, up, inside, rms, ref in follow_clips(env, trainer, round(seconds / sim.control_dt), zero_action):
            counted = up & inside
            hinge += torch.where(counted, rms.double(), 0.0)
            height += torch.where(counted, (step.state.root_pos[:, 2] - ref[:, 2]).abs().double(), 0.0)
            count += counted.double()

    def mean(sums: torch.Tensor, rows: torch.Tensor) -> float:
        return float(sums[rows].sum() / count[rows].sum().clamp(min=1))

    every = torch.ones(num_envs, dtype=torch.bool)
    result = {"run": str(run), "controller": "zero action" if zero_action else "policy",
              "rms_hinge_error_rad": round(mean(hinge, every), 4),
              "root_height_error_m": round(mean(height, every), 4),
              "still_up": round(float(up.float().mean()), 4)}
    if per_clip:
        result["per_clip"] = {}
        for c in first_clip.unique().tolist():
            rows = first_clip == c
            result["per_clip"][env.library.clip_ids[c]] = [int(rows.sum()), round(float(up[rows].float().mean()), 3),
                                                           round(mean(hinge, rows), 3)]
    return result


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--per-clip", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(json.dumps(pose_error(args.runs[0], args.seconds, args.num_envs, args.seed, True, args.per_clip)))
    for run in args.runs:
        print(json.dumps(pose_error(run, args.seconds, args.num_envs, args.seed, False, args.per_clip)))


if __name__ == "__main__":
    main()
