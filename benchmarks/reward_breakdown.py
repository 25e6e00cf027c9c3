"""What a policy earns under its run's training conditions, term by term.

    python benchmarks/reward_breakdown.py RUN_DIR [--policy-from RUN_DIR2] [--dataset DIR] \
        [--steps 300] [--num-envs 64] [--seed 0]

Runs RUN_DIR's environment (its task, reference-state starts, blocks in any direction) with the policy
*sampling* its actions as in training, for `--steps` control steps, and prints one JSON
line: the mean per-step task reward, skill reward (RUN_DIR's discriminator), tracking
reward, the falls and the episodes the task ended (a knocked-over location block), and
the mean signed turn rate (deg/s, + = left). `--policy-from` warm-starts the policy (and
normaliser) from another run first, as `padl train --init` would, so two policies can be
scored by the same discriminator and the same episodes: e.g. the skill policy a task run
started from against what the task run learnt.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.character.rotations import heading_angle, wrap_angle
from padl.embedding.checkpoint import read_checkpoint
from padl.errors import PadlError, exit_with_error
from padl.rl.discriminator import skill_reward
from padl.rl.evaluate import open_trained_run


@torch.no_grad()
def breakdown(run: Path, policy_from: Path | None, dataset: Path | None, steps: int, num_envs: int, seed: int) -> dict:
    sim, env, trainer = open_trained_run(run, num_envs, seed, dataset=dataset)
    with sim:
        if policy_from is not None:
            trainer.warm_start(read_checkpoint(policy_from)[1])
        env.compute_tracking = True
        obs = trainer.obs = env.reset()
        sums = dict.fromkeys(("task_reward", "skill_reward", "track_reward", "turn"), 0.0)
        falls = task_ends = 0
        last = heading_angle(sim.get_state().root_quat)
        for _ in range(steps):
            step = env.step(trainer.policy.distribution(trainer.obs_norm(obs)).sample())
            obs = step.obs
            logits = trainer.disc(trainer.disc_norm(step.char_obs_prev), trainer.disc_norm(step.char_obs_next), step.latents)
            sums["task_reward"] += step.task_reward.mean().item()
            sums["skill_reward"] += skill_reward(logits).mean().item()
            sums["track_reward"] += step.track_reward.mean().item()
            heading = heading_angle(step.state.root_quat)
            change = wrap_angle(heading - last)
            last = heading
            going = ~(step.terminated | step.truncated)  # a reset's jump in heading is no turn
            sums["turn"] += change[going].mean().item() if going.any() else 0.0
            falls += int(step.fell.sum())
            task_ends += int((env.task.terminate(step.state) & ~step.fell).sum())
    out = {"run": str(run), "policy": str(policy_from or run), "steps": steps, "num_envs": num_envs}
    out.update({k: round(v / steps, 4) for k, v in sums.items() if k != "turn"})
    out.update(falls=falls, task_ends=task_ends, turn_deg_s=round(sums["turn"] / steps / sim.control_dt * 57.29578, 2))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("--policy-from", type=Path)
    p.add_argument("--dataset", type=Path, help="the run's dataset (default: the built-in one)")
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.set_num_threads(1)
    try:
        print(json.dumps(breakdown(args.run, args.policy_from, args.dataset, args.steps, args.num_envs, args.seed)))
    except PadlError as e:
        exit_with_error(e)


if __name__ == "__main__":
    main()
