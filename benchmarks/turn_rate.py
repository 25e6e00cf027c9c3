"""Does a policy walk straight or in circles? Path, displacement and turn rate from standing starts.

    python benchmarks/turn_rate.py RUN_DIR [RUN_DIR ...] [--clip walk] [--seconds 5] [--num-envs 32] [--seed 0] [--blind]

Every environment starts from the standing pose under the clip's z (as in `padl play`)
and runs the policy's mean action for `--seconds`; the run's own task supplies the goals
(a location policy gets its blocks, 2-8 m away in random directions). Prints one JSON
line per run, over the episodes still up at the end: `still_up`, `path_m` (ground distance
the pelvis travelled), `displacement_m` (start to end, straight), `turn_deg_s` (mean
signed heading change per second, + = left) and `abs_turn_deg_s` (its magnitude per
episode, averaged). A policy whose turning follows its goal turns both ways
(turn_deg_s well below abs_turn_deg_s); one that turns the same way whatever its goal
has turn_deg_s = abs_turn_deg_s. For the block tasks `toward_deg_s` is the signed turn rate
with + = towards the side the block started on (mean of turn rate x sign of the block's
initial bearing): a policy that steers to its block has it positive, near abs_turn_deg_s;
one blind to its goal has it near 0. `--blind` zeroes the policy's first-layer weights on its
goal inputs first: a turn that survives it does not come from the goal at all.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.character.rotations import heading_angle, wrap_angle
from padl.errors import PadlError, exit_with_error
from padl.rl.evaluate import follow_clips, open_trained_run


@torch.no_grad()
def turn_rate(run: Path, clip: str, seconds: float, num_envs: int, seed: int, blind: bool = False) -> dict:
    sim, env, trainer = open_trained_run(run, num_envs, seed, rsi_prob=0.0)
    with sim:
        if blind:
            trainer.policy.mean[0].weight[:, env.char_obs_size:env.char_obs_size + env.goal_dim] = 0.0
        env.library.sample_only([clip])
        trainer.obs = env.reset()
        state = sim.get_state()
        start, last_heading = state.root_pos[:, :2].clone(), heading_angle(state.root_quat)
        # block tasks: which side (+1 left, -1 right) of the heading the block starts on
        side = torch.sign(env.task.goal_features(state)[:, 1]) if env.task.num_blocks else None
        path, turn = torch.zeros(num_envs), torch.zeros(num_envs)
        up = torch.ones(num_envs, dtype=torch.bool)  # (follow_clips's own from the first step on)
        # a fall (or a physics restart) ends "up"; no truncation within 10 s
        for step, up, *_ in follow_clips(env, trainer, round(seconds / sim.control_dt), zero_action=False):
            heading = heading_angle(step.state.root_quat)
            change = wrap_angle(heading - last_heading)
            last_heading = heading
            turn += change * up
            path += step.state.root_lin_vel[:, :2].norm(dim=-1) * sim.control_dt * up
        displacement = (step.state.root_pos[:, :2] - start).norm(dim=-1)
    rate = torch.rad2deg(turn[up]) / seconds
    mean = lambda t: round(t.mean().item(), 3) if t.numel() else None  # noqa: E731
    return {"run": str(run), **({"blind": True} if blind else {}), "clip": clip, "seconds": seconds, "still_up": round(up.float().mean().item(), 3),
            "path_m": mean(path[up]), "displacement_m": mean(displacement[up]), "turn_deg_s": mean(rate),
            "abs_turn_deg_s": mean(rate.abs()),
            "toward_deg_s": mean(rate * side[up]) if side is not None else None}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--clip", default="walk")
    p.add_argument("--seconds", type=float, default=5.0, help="at most 10 (the episode length)")
    p.add_argument("--num-envs", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--blind", action="store_true", help="zero the policy's weights on its goal inputs")
    args = p.parse_args()
    torch.set_num_threads(1)
    try:
        for run in args.runs:
            print(json.dumps(turn_rate(run, args.clip, args.seconds, args.num_envs, args.seed, args.blind)), flush=True)
    except PadlError as e:
        exit_with_error(e)


if __name__ == "__main__":
    main()
