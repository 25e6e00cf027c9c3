"""The right skill for each caption: the skill policy prompted with every caption of every clip
(from standing starts, as `padl.eval.coverage` rolls them out), each trajectory scored by its
coverage AUC against every clip of the dataset.

The clip a trajectory covers best is the one whose AUC it raises most above what its standing
start state alone covers (AUC minus the clip's standing AUC): the start is the same for every
caption, and a clip close to standing (the walk: 0.72 of it is covered by the standing pose)
would otherwise be the answer for any trajectory that stays upright. Ties go to the clip first
in the dataset.

Per clip: the AUC of its captions' trajectories against the clip itself, and the clip they
cover best (the highest mean gain). Overall: the confusion table (caption's clip down,
best-covered clip across, one count per trajectory), top-1 (the share of trajectories whose
best-covered clip is their caption's; `top1_by_auc` the same by the AUC alone), and the fall
rate (the share of trajectories whose pelvis went below the fall height of their caption's
clip: 0.3 m, lower for clips whose reference goes lower, as in training)."""

from __future__ import annotations

from pathlib import Path

import torch

from padl.eval.coverage import EPS_UNIT, CaptionRuns, caption_runs, coverage_from_nearest, curve_auc
from padl.eval.rollout import CONTROL_STEPS


def skills_result(runs: CaptionRuns) -> dict:
    """-> {"clips", "per_clip": {clip: {"auc", "standing_auc", "best", "best_gain", "fall_rate"}},
    "confusion": {clip: {best clip: count}}, "top1", "top1_by_auc", "fall_rate", "trajectories",
    settings...}."""
    ids, eps = runs.clip_ids, runs.eps
    n, c = len(runs.captions), len(ids)
    auc = torch.zeros(n, c, dtype=torch.float64)  # trajectory i's AUC against clip j
    for i in range(n):
        for j in range(c):
            auc[i, j] = curve_auc(eps, coverage_from_nearest(runs.nearest(i, j), eps))
    floor = torch.tensor([curve_auc(eps, curve) for curve in runs.standing_curves()], dtype=torch.float64)
    gain = auc - floor[None, :]
    best = gain.argmax(dim=1)  # the first maximum: dataset order breaks ties
    confusion: dict[str, dict[str, int]] = {}
    per_clip = {}
    for j in sorted(set(runs.clip.tolist())):
        rows = runs.clip == j
        mean, mean_gain = auc[rows].mean(dim=0), gain[rows].mean(dim=0)
        top = int(mean_gain.argmax())
        per_clip[ids[j]] = {"auc": round(float(mean[j]), 4), "standing_auc": round(float(floor[j]), 4),
                            "best": ids[top], "best_gain": round(float(mean_gain[top]), 4),
                            "fall_rate": round(float(runs.fell[rows].double().mean()), 4)}
        counts: dict[str, int] = {}
        for b in best[rows].tolist():
            counts[ids[b]] = counts.get(ids[b], 0) + 1
        confusion[ids[j]] = counts
    return {
        **runs.settings,
        "eps_unit": EPS_UNIT[runs.features],
        "eps": [round(float(e), 4) for e in eps],
        "clips": [ids[j] for j in sorted(set(runs.clip.tolist()))],
        "per_clip": per_clip,
        "confusion": confusion,
        "top1": round(float((best == runs.clip).double().mean()), 4),
        "top1_by_auc": round(float((auc.argmax(dim=1) == runs.clip).double().mean()), 4),
        "fall_rate": round(float(runs.fell.double().mean()), 4),
        "trajectories": n,
    }


def evaluate_skills(checkpoint: Path, episodes_per_caption: int = 1, embedding: Path | None = None,
                    dataset: Path | None = None, steps: int = CONTROL_STEPS, seed: int = 0, backend: str = "mujoco_cpu",
                    device: torch.device | str = "cpu", features: str = "pose") -> dict:
    """The skill confusion of the skill policy of `checkpoint` over the dataset's captions. The
    dataset must hold the skill space's clips (the ones the policy learned), no more, no fewer."""
    return skills_result(caption_runs(checkpoint, episodes_per_caption, embedding, dataset, steps, seed, backend,
                                      device, features, same_clips=True))
