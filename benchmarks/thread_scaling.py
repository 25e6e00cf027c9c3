"""Samples/s of the physics, the environment step and training for 1, 2, 4, ... simulation threads.

    python benchmarks/thread_scaling.py [--num-envs 256] [--seconds 5] [--train-samples 32768] [--device cpu]
        [--preset cpu|paper] [--threads N ...]

One JSON line per thread count, up to the machine's cores: `padl bench sim`'s three rates (the
project's physics loop, the full environment step, stock `mujoco.rollout`), then, with
`--train-samples`, a fresh skill-task training run on that many threads (the learner on
`--device`).
"""

from __future__ import annotations

import argparse
import json
import os

import torch

from padl.bench import bench_sim, bench_train
from padl.errors import PadlError, exit_with_error
from padl.rl.device import resolve_device


def thread_counts(cores: int) -> list[int]:
    """1, 2, 4, ... below `cores`, then `cores` itself."""
    counts, t = [], 1
    while t < cores:
        counts.append(t)
        t *= 2
    return counts + [cores]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--train-samples", type=int, default=0, help="also train this many samples per thread count")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--preset", default="cpu", choices=["cpu", "paper"])
    parser.add_argument("--threads", type=int, nargs="+", help="these thread counts (default: 1, 2, 4, ... cores)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        resolve_device(args.device)  # refuse a device this machine lacks before measuring anything
    except PadlError as exc:
        exit_with_error(exc)
    for threads in args.threads or thread_counts(os.cpu_count() or 1):
        row = {"threads": threads, **bench_sim(args.num_envs, args.seconds, threads=threads)}
        if args.train_samples:
            trained = bench_train(args.num_envs, args.train_samples, args.device, args.preset, threads, sim_seconds=0)
            row.update(train_samples_per_s=trained["train_samples_per_s"], device=trained["device"], preset=args.preset)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
