"""Calibration of the pose coverage and the shipped skill policy's coverage and skill confusion.

    python benchmarks/coverage_calibration.py [--checkpoint padl/data/checkpoints/policies/skill] [--features pose]

Prints one JSON object:

- `replay`: every clip of the built-in dataset replayed without physics through the simulator
  (each frame's state set with `Simulator.reset` and read back as a rollout records it, turned
  and moved across the floor), its coverage of its own clip at the smallest non-zero eps
  (`at_smallest_eps`, mean and minimum over clips; goal ≥ 0.99), and the same replay half a
  control step late (`half_step_late`: how much a tiny timing offset costs);
- `other_clip`: the median over ordered pairs of clips of one clip's replay covering another,
  per eps;
- `standing`: the standing pose's AUC per clip;
- `policy`: the skill policy's coverage curve (first and last value; goal: at most 0.1 at the
  smallest eps, at least 0.7 at the largest), AUC with its 95 % interval, and `padl eval skills`'
  top-1 and fall rate, from one rollout (the same as `padl eval coverage` and `padl eval skills`
  with default flags).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import torch

from padl.character.rotations import axis_angle_to_quat, quat_mul
from padl.eval.coverage import (
    caption_runs,
    clip_grid_qpos,
    coverage_curve,
    coverage_result,
    curve_auc,
    feature_eps_grid,
)
from padl.eval.pose import pose_points
from padl.eval.rollout import standing_starts
from padl.eval.skills import skills_result
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.sim import SimConfig, make_simulator

SHIPPED = Path(__file__).resolve().parents[1] / "padl" / "data" / "checkpoints" / "policies" / "skill"


def simulator_replay(library: MotionLibrary, clip: int, times: torch.Tensor, turn: float = 0.9) -> torch.Tensor:
    """The clip's states at `times`, turned by `turn` about +z and moved 3 m, set in the simulator
    and read back (float32, as `roll_out` records them): qpos (n, 38)."""
    state = library.state(torch.full((len(times),), clip), times)
    qpos, qvel = state.qpos.clone(), state.qvel.clone()
    c, s = math.cos(turn), math.sin(turn)
    x, y = qpos[:, 0].clone(), qpos[:, 1].clone()
    qpos[:, 0], qpos[:, 1] = c * x - s * y + 3.0, s * x + c * y - 1.0
    turn_q = axis_angle_to_quat(torch.tensor([0.0, 0.0, 1.0], dtype=qpos.dtype), torch.tensor(turn, dtype=qpos.dtype))
    qpos[:, 3:7] = quat_mul(turn_q.expand(len(qpos), 4), qpos[:, 3:7])
    with make_simulator(SimConfig(backend="mujoco_cpu", num_envs=len(qpos), threads=0)) as sim:
        sim.reset(torch.arange(len(qpos)), qpos, qvel)
        return sim.get_state().character_qpos().float().clone()


def calibrate(features: str) -> dict:
    library = MotionLibrary(load_dataset())
    eps = feature_eps_grid(features)
    tree, idx = library.tree, library.obs_indices
    refs = [pose_points(clip_grid_qpos(library, c), tree, idx) for c in range(library.num_base_clips)]
    at, late = {}, {}
    for c, cid in enumerate(library.base_ids):
        times = torch.arange(0.0, float(library.duration[c]) + 1e-9, 1 / 30, dtype=torch.float64)
        traj = pose_points(simulator_replay(library, c, times), tree, idx)
        at[cid] = float(coverage_curve(refs[c], traj, eps[1:2]))
        shifted = pose_points(simulator_replay(library, c, times + 1 / 60), tree, idx)
        late[cid] = float(coverage_curve(refs[c], shifted, eps[1:2]))
    pairs = torch.stack([coverage_curve(refs[r], refs[t], eps) for r in range(len(refs)) for t in range(len(refs))
                         if r != t])
    stand = pose_points(standing_starts(1)[0], tree, idx)
    return {
        "eps_smallest_nonzero": round(float(eps[1]), 4),
        "replay": {"at_smallest_eps": {"mean": round(sum(at.values()) / len(at), 4), "min": round(min(at.values()), 4)},
                   "half_step_late": {"mean": round(sum(late.values()) / len(late), 4),
                                      "min": round(min(late.values()), 4)}},
        "other_clip": {"eps": [round(float(e), 3) for e in eps[::5]],
                       "median_coverage": [round(float(v), 3) for v in pairs.median(dim=0).values[::5]]},
        "standing": {cid: round(curve_auc(eps, coverage_curve(r, stand, eps)), 3)
                     for cid, r in zip(library.base_ids, refs)},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", type=Path, default=SHIPPED)
    ap.add_argument("--features", choices=["pose", "discriminator"], default="pose")
    args = ap.parse_args()
    torch.set_num_threads(1)
    started = time.time()
    out = {"features": args.features, "checkpoint": str(args.checkpoint)}
    if args.features == "pose":
        out["calibration"] = calibrate(args.features)
    runs = caption_runs(args.checkpoint, features=args.features, same_clips=True)
    cov, skills = coverage_result(runs), skills_result(runs)
    out["policy"] = {
        "coverage_first": cov["coverage"][0], "coverage_at_smallest_nonzero_eps": cov["coverage"][1],
        "coverage_last": cov["coverage"][-1], "auc": cov["auc"], "auc_ci": cov["auc_ci"],
        "standing_auc": cov["standing"]["auc"], "top1": skills["top1"], "top1_by_auc": skills["top1_by_auc"],
        "fall_rate": skills["fall_rate"],
        "spans_0.1_to_0.7": cov["coverage"][0] <= 0.1 and cov["coverage"][-1] >= 0.7,
    }
    out["wall_s"] = round(time.time() - started, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
