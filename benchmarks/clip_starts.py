"""Does a skill policy carry on with one clip, e.g. walk? Episodes from that clip's states only.

    python benchmarks/clip_starts.py RUN_DIR [RUN_DIR ...] --clip walk [--seconds 5] [--num-envs 64] [--seed 0] [--standing]

Every episode starts from a random state of `--clip` (its z is that clip's latent)
and is driven by the run's policy (mean action) and, as the baseline, by the zero
action (the default pose held by PD) for `--seconds`, without resets. Prints one
JSON line per run and controller: the share of episodes still up at the end, the
mean time up, the pelvis's mean horizontal speed while up (its displacement over
the time up), the clip's own mean root speed, and the mean RMS hinge error against
the clip at the same phase while up (looping clips wrap; other clips count only
while inside the clip). `--standing`: every episode starts from the standing pose
instead, still under the clip's z (as in `padl play`): does the policy set off?
(no hinge error then: the standing start has no phase in the clip.)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.errors import PadlError, exit_with_error
from padl.rl.evaluate import follow_clips, open_trained_run


@torch.no_grad()
def clip_starts(run: Path, clip_id: str, seconds: float, num_envs: int, seed: int, zero_action: bool,
                standing: bool = False) -> dict:
    sim, env, trainer = open_trained_run(run, num_envs, seed, rsi_prob=0.0 if standing else 1.0)
    with sim:
        lib, dt = env.library, sim.control_dt
        clip = lib.index(clip_id)
        lib.sample_only([clip_id])
        trainer.obs = env.reset()  # every episode from this clip now
        ends = lib.qpos[lib.start[clip], :2], lib.qpos[lib.start[clip] + lib.num_frames[clip] - 1, :2]
        clip_speed = float((ends[1] - ends[0]).norm() / lib.duration[clip])
        start_xy = sim.get_state().root_pos[:, :2].clone()
        last_xy = start_xy.clone()
        up = torch.ones(num_envs, dtype=torch.bool)  # (follow_clips's own from the first step on)
        steps_up = torch.zeros(num_envs)
        hinge, count = torch.zeros(num_envs, dtype=torch.float64), torch.zeros(num_envs, dtype=torch.float64)
        # a fall (or a physics restart) ends "up"; no truncation within 10 s
        for step, up, inside, rms, _ in follow_clips(env, trainer, round(seconds / dt), zero_action):
            steps_up += up.float()
            last_xy = torch.where(up[:, None], step.state.root_pos[:, :2], last_xy)
            counted = up & inside
            hinge += torch.where(counted, rms.double(), 0.0)
            count += counted.double()
    time_up = steps_up * dt
    moved = (last_xy - start_xy).norm(dim=-1)
    alive = time_up > 0
    hinge_error = None if standing else round(float(hinge.sum() / count.sum().clamp(min=1)), 4)
    return {"run": str(run), "controller": "zero action" if zero_action else "policy", "clip": clip_id,
            "start": "standing" if standing else "clip", "episodes": num_envs, "still_up": round(float(up.float().mean()), 4),
            "mean_time_up_s": round(float(time_up.mean()), 3),
            "speed_mps": round(float(moved[alive].sum() / time_up[alive].sum().clamp(min=1e-9)), 3),
            "clip_speed_mps": round(clip_speed, 3),
            "rms_hinge_error_rad": hinge_error}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--clip", required=True)
    parser.add_argument("--seconds", type=float, default=5.0, help="at most 10 (the episode length)")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--standing", action="store_true", help="start standing, under the clip's z")
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        print(json.dumps(clip_starts(args.runs[0], args.clip, args.seconds, args.num_envs, args.seed, True,
                                     args.standing)))
        for run in args.runs:
            print(json.dumps(clip_starts(run, args.clip, args.seconds, args.num_envs, args.seed, False,
                                         args.standing)))
    except PadlError as exc:  # e.g. a clip the library does not have, a run that is not a policy run
        exit_with_error(exc)


if __name__ == "__main__":
    main()
