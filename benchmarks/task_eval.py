"""`padl eval task` under fixed conditions, so that runs trained differently compare.

    python benchmarks/task_eval.py RUN_DIR [RUN_DIR ...] [--episodes 32] [--seed 0] [--standing] [--clip walk ...] [--per-clip] [--goal KEY=VALUE ...] [--skill-text TEXT] [--threads 0]

`padl eval task` starts each run's episodes as that run was trained (its own
share of reference-state starts, all the dataset's clips by weight). Here every
run gets the same starts: `--standing` = all from the standing pose (as in
`padl play`), otherwise all from reference states; `--clip` (repeatable) = the
episodes' skills (z and reference states) only from these clips. Prints one JSON
line per run: `padl eval task`'s keys, the conditions, and for location and strike
the mean horizontal distance to the block at the start, the mean closest
distance reached and the mean approach speed (pelvis ground velocity toward the
block, per episode then over episodes; session 10). `--per-clip` evaluates each clip
on its own (`--episodes` each; all the dataset's clips, or the `--clip` ones) and
prints one line per run and clip (session 12). `--goal` (repeatable) overrides the runs' goal
config, e.g. `--goal facing_point_prob=1` aims facing at points 2-8 m away, re-aimed every step,
as `padl play` aims it at an object (session 14). `--skill-text` conditions every episode on
one skill command's text latent (the shipped embedding), as `padl play` does (session 15).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.errors import PadlError, exit_with_error
from padl.motion.dataset import load_dataset
from padl.rl.evaluate import evaluate_task


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--standing", action="store_true", help="every episode from the standing pose")
    parser.add_argument("--clip", action="append", default=None, help="skill clip (repeatable)")
    parser.add_argument("--per-clip", action="store_true", help="one evaluation per clip")
    parser.add_argument("--goal", action="append", default=None, metavar="KEY=VALUE",
                        help="override of the runs' goal config (repeatable)")
    parser.add_argument("--skill-text", default=None, metavar="TEXT",
                        help="every episode's z = this skill command's text latent, as in padl play")
    parser.add_argument("--threads", type=int, default=0,
                        help="simulator threads (0: one per core; 1 beside a training run)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        latent = None
        if args.skill_text is not None:
            from padl.embedding.space import SkillSpace
            latent = SkillSpace.load().encode_text([args.skill_text])[0]
        # one clip each: the built-in dataset's clips (those `padl eval task` evaluates on), or --clip's
        groups = ([[c] for c in (args.clip or [clip.id for clip in load_dataset().clips])]
                  if args.per_clip else [args.clip])
        for run in args.runs:
            for clips in groups:
                result = evaluate_task(run, args.episodes, args.seed, rsi_prob=0.0 if args.standing else 1.0,
                                       clips=clips, detail=True, goal=args.goal, latent=latent,
                                       threads=args.threads)
                result.update(run=str(run), start="standing" if args.standing else "clip", clips=clips or "all",
                              **({"goal": args.goal} if args.goal else {}),
                              **({"skill_text": args.skill_text} if latent is not None else {}))
                print(json.dumps(result), flush=True)
    except PadlError as exc:
        exit_with_error(exc)


if __name__ == "__main__":
    main()
