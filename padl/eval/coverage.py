"""Dataset coverage, as the PADL paper defines it, in features whose distance reads in metres.

For a clip m^ = (s^_0 .. s^_n) and a trajectory tau = (s_0 .. s_k) of the policy driven by
z = the text latent of a caption of that clip:

    coverage(eps) = (1/n) sum_i 1[ min_j d(s^_i, s_j) <= eps ]

Features (`features=`):

- "pose" (the default): d is the mean per-point position error in metres of 23 points of the
  character (17 body origins, hands, feet, sword tip, shield centre) in the heading frame
  (`padl.eval.pose`); eps runs over [0, 0.4] m in 41 points.
- "discriminator" (the paper's literal reading): d is the Euclidean distance of the 140
  character-state features the discriminator sees, normalised as it normalises them; eps runs
  over [0, 3] in 61 points.

Every trajectory starts from the standing pose (the same state for every caption), never from
the clip's own first frame, and runs 300 control steps (10 s) without resets. The clip's states
are taken on the 30 Hz control grid (all n+1 of them). The curve is averaged over a clip's
captions (and episodes), then over clips; the area under it is reported divided by the eps range
(1.0: every state of every clip matched exactly), with a bootstrap confidence interval over the
trajectories (captions and episodes) of each clip. The standing pose's own coverage (the start
state alone) is reported beside it: every trajectory contains it, so no curve is below it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor

from padl.embedding.space import SkillSpace
from padl.env.task_env import EnvConfig
from padl.errors import PadlError
from padl.eval.pose import pose_distances, pose_points
from padl.eval.rollout import CONTROL_STEPS, feature_normalizer, load_skill_policy, roll_out, standing_starts
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary

FEATURES = ("pose", "discriminator")
EPS_RANGE = {"pose": (0.4, 41), "discriminator": (3.0, 61)}  # (top, points) of each feature space's eps grid
EPS_UNIT = {"pose": "m, mean per-point position error", "discriminator": "normalised feature distance"}
EPS_MAX, EPS_POINTS = EPS_RANGE["pose"]
CONTROL_DT = 1.0 / 30.0
BOOTSTRAP_RESAMPLES = 1000
CI_LEVEL = 0.95
_ROWS = 256  # reference states per distance block (bounds the memory of one block)


def nearest_distances(reference: Tensor, trajectory: Tensor) -> Tensor:
    """(n,) each reference state's distance to its nearest trajectory state. Feature vectors
    (n, F), (k, F): Euclidean distance; poses (n, P, 3), (k, P, 3): mean per-point distance (m)."""
    if len(reference) == 0 or len(trajectory) == 0:
        raise PadlError("coverage needs a reference and a trajectory of at least one state each")
    if reference.shape[1:] != trajectory.shape[1:] or reference.dim() not in (2, 3):
        raise PadlError(f"reference states {tuple(reference.shape[1:])} and trajectory states "
                        f"{tuple(trajectory.shape[1:])} are not of one feature space")
    out = []
    for rows in reference.split(_ROWS):
        if rows.dim() == 3:
            dist = pose_distances(rows, trajectory)
        else:  # exact differences: the matrix-product shortcut leaves ~1e-7 where two states are equal
            dist = torch.cdist(rows.double()[None], trajectory.double()[None], compute_mode="donot_use_mm_for_euclid_dist")[0]
        out.append(dist.min(dim=1).values)
    return torch.cat(out)


def coverage_from_nearest(nearest: Tensor, eps: Tensor) -> Tensor:
    """(E,) the share of nearest distances (n,) at most eps[e] (a distance equal to eps counts)."""
    return (nearest.double()[None, :] <= eps.double()[:, None]).double().mean(dim=1)


def coverage_curve(reference: Tensor, trajectory: Tensor, eps: Tensor) -> Tensor:
    """(E,) the share of the reference states within eps[e] of some trajectory state
    (states as in `nearest_distances`)."""
    return coverage_from_nearest(nearest_distances(reference, trajectory), eps)


def curve_auc(eps: Tensor, values: Tensor) -> float:
    """Area under values(eps) by the trapezoid rule, divided by the eps range."""
    eps, values = eps.double(), values.double()
    span = float(eps[-1] - eps[0])
    if span <= 0:
        raise PadlError("the eps grid needs two or more increasing values")
    return float(torch.trapezoid(values, eps)) / span


def eps_grid(points: int = EPS_POINTS, top: float = EPS_MAX) -> Tensor:
    return torch.linspace(0.0, top, points, dtype=torch.float64)


def feature_eps_grid(features: str) -> Tensor:
    top, points = EPS_RANGE[check_features(features)]
    return eps_grid(points, top)


def check_features(features: str) -> str:
    if features not in FEATURES:
        raise PadlError(f"--features must be one of {', '.join(FEATURES)}, got {features!r}")
    return features


def bootstrap_auc_ci(groups: list[Tensor], resamples: int = BOOTSTRAP_RESAMPLES, level: float = CI_LEVEL,
                     seed: int = 0) -> tuple[float, float]:
    """A percentile bootstrap interval of mean over groups of (mean of the group's values).
    Each group (one clip's per-trajectory AUCs) is resampled with replacement on its own, so the
    interval reflects which captions and episodes were drawn, for the fixed set of clips."""
    if not groups or any(len(g) == 0 for g in groups):
        raise PadlError("the bootstrap needs at least one value in every group")
    if not 0 < level < 1 or resamples < 1:
        raise PadlError("the bootstrap needs a level in (0, 1) and at least one resample")
    gen = torch.Generator().manual_seed(seed)
    means = torch.zeros(resamples, dtype=torch.float64)
    for g in groups:
        g = g.double()
        pick = torch.randint(len(g), (resamples, len(g)), generator=gen)
        means += g[pick].mean(dim=1)
    means /= len(groups)
    tail = (1 - level) / 2
    low, high = torch.quantile(means, torch.tensor([tail, 1 - tail], dtype=torch.float64)).tolist()
    return low, high


def clip_grid_qpos(library: MotionLibrary, clip: int) -> Tensor:
    """The clip's states on the 30 Hz control grid from its first frame to its last: qpos (n, 38)."""
    times = torch.arange(0.0, float(library.duration[clip]) + 1e-9, CONTROL_DT, dtype=torch.float64)
    return library.state(torch.full((len(times),), clip), times).qpos


@dataclass
class CaptionRuns:
    """A skill policy prompted with every caption of every clip, from standing starts.
    trajectories[t, i] is the feature of trajectory i's state at step t (step 0: the standing
    start); clip[i] is the index in clip_ids of the clip whose caption drove it; references[c]
    are clip c's states on the control grid in the same features; fell[i] says whether
    trajectory i's pelvis went below its clip's fall height."""

    clip_ids: list[str]
    clip: Tensor
    captions: list[str]
    references: list[Tensor]
    trajectories: Tensor
    fell: Tensor
    features: str
    eps: Tensor
    settings: dict

    def nearest(self, i: int, clip: int) -> Tensor:
        """(n_clip,) clip's states' distances to the nearest state of trajectory i."""
        return nearest_distances(self.references[clip], self.trajectories[:, i])

    def standing_curves(self) -> list[Tensor]:
        """Each clip's coverage by the standing start state alone, (E,) per clip."""
        start = self.trajectories[:1, 0]
        return [coverage_curve(ref, start, self.eps) for ref in self.references]


def caption_runs(checkpoint: Path, episodes_per_caption: int = 1, embedding: Path | None = None,
                 dataset: Path | None = None, steps: int = CONTROL_STEPS, seed: int = 0, backend: str = "mujoco_cpu",
                 device: torch.device | str = "cpu", features: str = "pose", same_clips: bool = False) -> CaptionRuns:
    """Roll out the skill policy of `checkpoint` once per caption and episode of every clip of
    the dataset (`embedding`: the skill space the policy was trained in; None: the shipped one).
    Episode 0 of a caption plays the policy's mean action; episodes 1.. draw actions from it.
    `same_clips`: refuse a dataset whose clips are not the skill space's."""
    check_features(features)
    if not 1 <= episodes_per_caption <= 64:
        raise PadlError("--episodes-per-caption must be in [1, 64]")
    loaded = load_skill_policy(checkpoint, device)
    data = load_dataset(dataset)
    library = MotionLibrary(data)  # the dataset's own clips, without variants: captions belong to them
    space = SkillSpace.load(embedding)
    if same_clips and sorted(space.clip_ids) != sorted(library.base_ids):
        extra = sorted(set(library.base_ids) - set(space.clip_ids))
        missing = sorted(set(space.clip_ids) - set(library.base_ids))
        raise PadlError(f"{data.root}: its clips differ from the skill space's (only in the dataset: "
                        f"{', '.join(extra) or 'none'}; only in the skill space: {', '.join(missing) or 'none'})")
    clips, captions = [], []
    for c, entry in enumerate(data.clips):
        for caption in entry.captions:
            clips += [c] * episodes_per_caption
            captions += [caption] * episodes_per_caption
    texts = sorted(set(captions))
    by_text = dict(zip(texts, space.encode_text(texts)))
    z = torch.stack([by_text[c] for c in captions])
    sample = torch.tensor([i % episodes_per_caption != 0 for i in range(len(clips))])
    qpos, qvel = standing_starts(len(clips))
    run = roll_out(loaded, qpos, qvel, z, steps, sample=sample, seed=seed, backend=backend)
    clip_t = torch.tensor(clips)
    cfg = EnvConfig()
    low = library.min_root_height[clip_t].float() - cfg.clip_fall_margin
    fall_at = torch.minimum(torch.full_like(low, cfg.fall_height), low) if cfg.clip_fall_height else \
        torch.full_like(low, cfg.fall_height)
    fell = (run.root_pos[1:, :, 2] < fall_at[None]).any(dim=0)
    if features == "pose":
        idx = library.obs_indices
        refs = [pose_points(clip_grid_qpos(library, c), library.tree, idx) for c in range(library.num_base_clips)]
        t1, n = run.qpos.shape[:2]
        traj = pose_points(run.qpos.flatten(0, 1), library.tree, idx).float().unflatten(0, (t1, n))
    else:
        norm = feature_normalizer(loaded, run.char_obs.shape[-1])
        obs, start, count = library.demo_table(CONTROL_DT)
        refs = [norm(obs[start[c] : start[c] + count[c]].float()) for c in range(library.num_base_clips)]
        traj = norm(run.char_obs)
    settings = {"checkpoint": str(checkpoint), "features": features, "start": "standing", "steps": steps,
                "episodes_per_caption": episodes_per_caption, "seed": seed}
    return CaptionRuns(list(library.base_ids), clip_t, captions, refs, traj, fell, features,
                       feature_eps_grid(features), settings)


def _rounded(values) -> list[float]:
    return [round(float(v), 4) for v in values]


def coverage_result(runs: CaptionRuns) -> dict:
    """The coverage of every clip by the trajectories its captions drove. -> {"eps", "coverage",
    "auc", "auc_ci", "per_clip": {clip: auc}, "standing": {...}, ...}."""
    eps = runs.eps
    curves: dict[int, list[Tensor]] = {}
    for i, c in enumerate(runs.clip.tolist()):
        curves.setdefault(c, []).append(coverage_from_nearest(runs.nearest(i, c), eps))
    clip_curves = {c: torch.stack(v).mean(0) for c, v in curves.items()}
    mean = torch.stack(list(clip_curves.values())).mean(0)
    aucs = [torch.tensor([curve_auc(eps, curve) for curve in v]) for v in curves.values()]
    low, high = bootstrap_auc_ci(aucs, seed=runs.settings["seed"])
    standing = runs.standing_curves()
    standing_mean = torch.stack([standing[c] for c in clip_curves]).mean(0)
    return {
        **runs.settings,
        "eps_unit": EPS_UNIT[runs.features],
        "eps": _rounded(eps),
        "coverage": _rounded(mean),
        "auc": round(curve_auc(eps, mean), 4),
        "auc_ci": [round(low, 4), round(high, 4)],
        "ci_level": CI_LEVEL,
        "bootstrap_resamples": BOOTSTRAP_RESAMPLES,
        "per_clip": {runs.clip_ids[c]: round(curve_auc(eps, curve), 4) for c, curve in clip_curves.items()},
        "standing": {"coverage": _rounded(standing_mean), "auc": round(curve_auc(eps, standing_mean), 4),
                     "per_clip": {runs.clip_ids[c]: round(curve_auc(eps, standing[c]), 4) for c in clip_curves}},
        "clips": len(clip_curves),
        "trajectories": len(runs.captions),
    }


def evaluate_coverage(checkpoint: Path, episodes_per_caption: int = 1, embedding: Path | None = None,
                      dataset: Path | None = None, steps: int = CONTROL_STEPS, seed: int = 0,
                      backend: str = "mujoco_cpu", device: torch.device | str = "cpu", features: str = "pose") -> dict:
    """Coverage of every clip of the dataset by the skill policy of `checkpoint`, prompted with
    each of the clip's captions (see `caption_runs` and `coverage_result`)."""
    return coverage_result(caption_runs(checkpoint, episodes_per_caption, embedding, dataset, steps, seed, backend,
                                        device, features))
