"""Where a strike policy's episodes go: per episode, how close it came to its block and when,
whether and when the block tipped, whether the character fell.

    python benchmarks/strike_episodes.py RUN_DIR [--clip walk ...] [--episodes 32] [--seed 5] [--summary]
                                         [--skill-text TEXT] [--goal KEY=VALUE ...] [--threads 0] [--timeline]

Standing starts (as in `padl play`), blocks 2-8 m in any direction, the policy's mean
action, one 10 s episode per environment (an environment is not restarted after its
episode ends). Prints one JSON line per episode (start and closest distance in m, the
time of the closest approach and of the tip in s, the lowest u* . up, fell, the block's
start bearing: its angle from the character's facing, 0-180 degrees) and a
summary line: the share tipped, the share that came within 0.8 m, the share that came
within 0.8 m of a block still standing at the end, the mean time of the closest
approach (session 13: the shipped strike policy reached its blocks late, mostly after
8 s, blocks 2 m away included). `--summary` prints the summary only. The summary also
gives the quartiles of the tip times of the tipped episodes (session 16) and the share
tipped by start bearing: ahead (< 60 degrees), beside (60-120), behind (>= 120) (session 18).
`--timeline` adds, for every whole second, the medians over the episodes still approaching
(running, block standing) of the distance to the block, ground speed, speed toward the
block and the block's bearing.

`--skill-text` conditions every episode on one skill command's text latent, and
`--goal` overrides the run's goal config, as in `task_eval.py`: `padl play`'s demo
scene is `--goal min_distance=3 --goal max_distance=3 --skill-text "shield charge
forward"`. `--threads 1` beside a training run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.env.tasks.rewards import compute_block_up, compute_heading_velocity_terms
from padl.errors import PadlError, exit_with_error
from padl.rl.evaluate import condition_on_latent, open_trained_run

NEAR_M = 0.8
BEARING_BINS = (("ahead", 0.0, 60.0), ("beside", 60.0, 120.0), ("behind", 120.0, float("inf")))


@torch.no_grad()
def strike_episodes(run: Path, episodes: int, seed: int, clips: list[str] | None,
                    latent: torch.Tensor | None = None, goal: list[str] | None = None,
                    threads: int = 0, timeline: bool = False) -> tuple[list[dict], dict]:
    sim, env, trainer = open_trained_run(run, episodes, seed=seed, rsi_prob=0.0, goal=goal, threads=threads)
    with sim:
        if trainer.cfg.task != "strike":
            raise PadlError(f"{run}: a {trainer.cfg.task} policy, not a strike one")
        if clips:
            env.library.sample_only(clips)
        if latent is not None:
            condition_on_latent(env, latent)
        obs = trainer.obs = env.reset()
        dt, n = sim.control_dt, episodes
        running = torch.ones(n, dtype=torch.bool)
        first = sim.get_state()
        start = closest = env.task.distance(first)
        bearing = env.task.bearing_deg(first)
        t_closest, t_tip = torch.zeros(n), torch.full((n,), float("nan"))
        lowest_up, fell = torch.ones(n), torch.zeros(n, dtype=torch.bool)
        seconds, per_second = round(1.0 / dt), []
        for k in range(env.max_steps):
            step = env.step(trainer.policy.distribution(trainer.obs_norm(obs)).mean)
            t = (k + 1) * dt
            dist = env.task.distance(step.state)
            nearer = running & (dist < closest)
            closest, t_closest = torch.where(nearer, dist, closest), torch.where(nearer, t, t_closest)
            lowest_up = torch.where(running, torch.minimum(lowest_up, compute_block_up(step.state.object_quat[:, 0])), lowest_up)
            t_tip = torch.where(running & step.success & t_tip.isnan(), t, t_tip)
            fell |= running & (step.fell | step.unstable)
            if timeline and (k + 1) % seconds == 0:  # the episodes this step was part of
                per_second.append(approach_medians(step.state, env.task, running & t_tip.isnan(), round(t, 2)))
            running &= ~(step.terminated | step.truncated)
            obs = step.obs
            if not running.any():
                break
    tipped = ~t_tip.isnan()
    rows = [{"start_m": round(float(start[i]), 2), "start_bearing_deg": round(float(bearing[i]), 1),
             "closest_m": round(float(closest[i]), 2),
             "closest_at_s": round(float(t_closest[i]), 2), "tipped": bool(tipped[i]),
             "tipped_at_s": None if not tipped[i] else round(float(t_tip[i]), 2),
             "lowest_up": round(float(lowest_up[i]), 3), "fell": bool(fell[i])} for i in range(n)]
    near = closest < NEAR_M
    summary = {"run": str(run), "clips": clips or "all", "episodes": n, "seed": seed,
               "tipped": round(float(tipped.float().mean()), 4), "near": round(float(near.float().mean()), 4),
               "near_not_tipped": round(float((near & ~tipped).float().mean()), 4),
               "fell": round(float(fell.float().mean()), 4),
               "mean_closest_at_s": round(float(t_closest.mean()), 2),
               "tipped_at_s_quartiles": ([round(float(q), 2) for q in
                                          torch.quantile(t_tip[tipped], torch.tensor([0.25, 0.5, 0.75]))]
                                         if tipped.any() else None),
               "tipped_by_bearing": tipped_by_bearing(bearing, tipped)}
    if timeline:
        summary["timeline"] = per_second
    return rows, summary


def approach_medians(state, task, approaching: torch.Tensor, t: float) -> dict:
    """Medians over the `approaching` episodes (still running, block still standing) at time t:
    distance to the block, ground speed, speed toward the block, the block's bearing."""
    n = int(approaching.sum())
    if n == 0:
        return {"t": t, "approaching": 0}
    v = state.root_lin_vel[:, :2]
    dist, toward, _ = compute_heading_velocity_terms(state.root_pos[:, :2], v, state.object_pos[:, 0, :2])
    med = lambda x: round(float(x[approaching].median()), 2)  # noqa: E731
    return {"t": t, "approaching": n, "distance_m": med(dist), "speed_mps": med(v.norm(dim=-1)),
            "toward_mps": med(toward), "bearing_deg": med(task.bearing_deg(state))}


def tipped_by_bearing(bearing_deg: torch.Tensor, tipped: torch.Tensor) -> dict[str, dict]:
    """The share tipped among the episodes whose block started ahead (bearing < 60 degrees),
    beside (60-120) or behind (>= 120): {bin: {"episodes": n, "tipped": share or None}}."""
    out = {}
    for name, lo, hi in BEARING_BINS:
        inside = (bearing_deg >= lo) & (bearing_deg < hi)
        n = int(inside.sum())
        out[name] = {"episodes": n, "tipped": round(float(tipped[inside].float().mean()), 4) if n else None}
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run", type=Path)
    parser.add_argument("--clip", action="append", default=None, help="skill clip (repeatable)")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--summary", action="store_true", help="print the summary line only")
    parser.add_argument("--skill-text", default=None, metavar="TEXT",
                        help="every episode's z = this skill command's text latent, as in padl play")
    parser.add_argument("--goal", action="append", default=[], metavar="KEY=VALUE",
                        help="override the run's goal config (e.g. min_distance=3)")
    parser.add_argument("--timeline", action="store_true",
                        help="add per-second medians of the episodes still approaching their block to the summary")
    parser.add_argument("--threads", type=int, default=0,
                        help="simulator threads (0: one per core; 1 beside a training run)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        latent = None
        if args.skill_text is not None:
            from padl.embedding.space import SkillSpace
            latent = SkillSpace.load().encode_text([args.skill_text])[0]
        rows, summary = strike_episodes(args.run, args.episodes, args.seed, args.clip, latent, args.goal,
                                        args.threads, args.timeline)
        if latent is not None:
            summary["skill_text"] = args.skill_text
    except PadlError as exc:
        exit_with_error(exc)
    for row in [] if args.summary else rows:
        print(json.dumps(row))
    print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
