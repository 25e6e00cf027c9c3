"""Dataset coverage, as the PADL paper defines it.

For a clip m^ = (s^_0 .. s^_n) and a trajectory tau = (s_0 .. s_k) of the policy driven by
z = the text latent of a caption of that clip, started at the clip's first frame:

    coverage(eps) = (1/n) sum_i 1[ min_j ||s^_i - s_j|| <= eps ]

in the character-state features the discriminator sees, normalised as it normalises them.
Here: the clip's states on the 30 Hz control grid (all n+1 of them), 300 control steps per
trajectory, eps swept over [0, 3], averaged over a clip's captions (and episodes), then over
clips. The area under the curve is reported normalised by the eps range (1.0: every state of
every clip matched at eps = 0).
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import Tensor

from padl.embedding.space import SkillSpace
from padl.errors import PadlError
from padl.eval.rollout import CONTROL_STEPS, clip_first_frames, feature_normalizer, load_skill_policy, roll_out
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary

EPS_MAX = 3.0
EPS_POINTS = 61


def coverage_curve(reference: Tensor, trajectory: Tensor, eps: Tensor) -> Tensor:
    """(E,) the share of the reference states (n, F) within eps[e] of some trajectory state (k, F)."""
    if len(reference) == 0 or len(trajectory) == 0:
        raise PadlError("coverage needs a reference and a trajectory of at least one state each")
    # exact differences: the matrix-product shortcut leaves ~1e-7 where two states are equal
    dist = torch.cdist(reference.double()[None], trajectory.double()[None], compute_mode="donot_use_mm_for_euclid_dist")
    nearest = dist[0].min(dim=1).values  # (n,)
    return (nearest[None, :] <= eps.double()[:, None]).double().mean(dim=1)


def curve_auc(eps: Tensor, values: Tensor) -> float:
    """Area under values(eps) by the trapezoid rule, divided by the eps range."""
    eps, values = eps.double(), values.double()
    span = float(eps[-1] - eps[0])
    if span <= 0:
        raise PadlError("the eps grid needs two or more increasing values")
    return float(torch.trapezoid(values, eps)) / span


def eps_grid(points: int = EPS_POINTS, top: float = EPS_MAX) -> Tensor:
    return torch.linspace(0.0, top, points, dtype=torch.float64)


def evaluate_coverage(checkpoint: Path, episodes_per_caption: int = 1, embedding: Path | None = None,
                      dataset: Path | None = None, steps: int = CONTROL_STEPS, seed: int = 0,
                      backend: str = "mujoco_cpu", device: torch.device | str = "cpu") -> dict:
    """Coverage of every clip of the dataset by the skill policy of `checkpoint`, prompted with
    each of the clip's captions (`embedding`: the skill space the policy was trained in; None:
    the shipped one). Episode 0 of a caption plays the policy's mean action; episodes 1.. draw
    actions from it. -> {"eps", "coverage", "auc", "per_clip": {clip: auc}, ...}."""
    if not 1 <= episodes_per_caption <= 64:
        raise PadlError("--episodes-per-caption must be in [1, 64]")
    loaded = load_skill_policy(checkpoint, device)
    data = load_dataset(dataset)
    library = MotionLibrary(data)
    space = SkillSpace.load(embedding)
    clips, captions = [], []
    for c, entry in enumerate(data.clips):
        for caption in entry.captions:
            for _ in range(episodes_per_caption):
                clips.append(c)
                captions.append(caption)
    clips_t = torch.tensor(clips)
    texts = sorted(set(captions))
    by_text = dict(zip(texts, space.encode_text(texts)))
    z = torch.stack([by_text[c] for c in captions])
    sample = torch.tensor([i % episodes_per_caption != 0 for i in range(len(clips))])
    qpos, qvel = clip_first_frames(library, clips_t)
    run = roll_out(loaded, qpos, qvel, z, steps, sample=sample, seed=seed, backend=backend)
    norm = feature_normalizer(loaded, run.char_obs.shape[-1])
    obs, start, count = library.demo_table(1.0 / 30.0)
    eps = eps_grid()
    per_clip_curves: dict[str, list[Tensor]] = {}
    for i, c in enumerate(clips):
        ref = norm(obs[start[c] : start[c] + count[c]].float())
        traj = norm(run.char_obs[:, i])
        per_clip_curves.setdefault(library.clip_ids[c], []).append(coverage_curve(ref, traj, eps))
    clip_curves = {cid: torch.stack(v).mean(0) for cid, v in per_clip_curves.items()}
    mean = torch.stack(list(clip_curves.values())).mean(0)
    return {
        "checkpoint": str(checkpoint),
        "eps": [round(float(e), 4) for e in eps],
        "coverage": [round(float(v), 4) for v in mean],
        "auc": round(curve_auc(eps, mean), 4),
        "per_clip": {cid: round(curve_auc(eps, curve), 4) for cid, curve in clip_curves.items()},
        "clips": len(clip_curves),
        "trajectories": len(clips),
        "steps": steps,
        "episodes_per_caption": episodes_per_caption,
        "seed": seed,
    }

