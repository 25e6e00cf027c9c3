"""How long the character stands under PD at its default pose when Gaussian noise of a
given std is added to zero actions (the policy's exploration noise, issue 5).

    python benchmarks/noise_standing.py [--stds 0 0.01 0.02 0.055] [--num-envs 16] [--seconds 10]

Actions use the cpu preset's mapping (`env.action_offset=default_pose`: a = 0 holds the
default pose); falls follow `HumanoidEnv`'s rule. Prints one JSON line per std: the
median and range of the first fall time over the environments (null: stood throughout).
"""

from __future__ import annotations

import argparse
import json
import statistics

import torch

from padl.env.actions import make_action_mapping
from padl.env.humanoid_env import HumanoidEnv
from padl.sim import SimConfig, make_simulator


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stds", type=float, nargs="+", default=[0.0, 0.01, 0.02, 0.055])
    ap.add_argument("--num-envs", type=int, default=16)
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with make_simulator(SimConfig(num_envs=args.num_envs)) as sim:
        env = HumanoidEnv(sim)
        env.actions = make_action_mapping(sim.layout, "default_pose")
        steps = round(args.seconds / sim.control_dt)
        for std in args.stds:
            env.reset()
            gen = torch.Generator().manual_seed(0)
            first = torch.full((args.num_envs,), -1)
            for t in range(steps):
                fallen = env.step(std * torch.randn(args.num_envs, env.action_size, generator=gen)).fallen
                first[fallen & (first < 0)] = t + 1
            fell = [int(f) * sim.control_dt for f in first if f > 0]
            print(json.dumps({
                "std": std, "log_std": None if std == 0 else round(float(torch.log(torch.tensor(std))), 2),
                "fell": len(fell), "envs": args.num_envs,
                "first_fall_s_median": round(statistics.median(fell), 2) if fell else None,
                "first_fall_s_range": [round(min(fell), 2), round(max(fell), 2)] if fell else None,
            }), flush=True)


if __name__ == "__main__":
    main()
