"""The pose coverage against references whose answer is known: a clip's own kinematic replay,
another clip's replay, and the standing pose (all from the motion library, no policy)."""

import math

import pytest
import torch

from padl.character.rotations import axis_angle_to_quat, quat_mul
from padl.errors import PadlError
from padl.eval.coverage import (
    CaptionRuns,
    bootstrap_auc_ci,
    clip_grid_qpos,
    coverage_curve,
    curve_auc,
    feature_eps_grid,
)
from padl.eval.pose import NUM_POINTS, pose_distances, pose_points
from padl.eval.rollout import standing_starts
from padl.eval.skills import skills_result
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary


@pytest.fixture(scope="module")
def library():
    return MotionLibrary(load_dataset())


@pytest.fixture(scope="module")
def clip_poses(library):
    return {cid: pose_points(clip_grid_qpos(library, c), library.tree, library.obs_indices)
            for c, cid in enumerate(library.base_ids)}


def _moved(qpos, angle: float, shift: tuple[float, float]):
    """qpos turned by `angle` about +z around the origin and moved by `shift` on the floor."""
    q = qpos.clone()
    c, s = math.cos(angle), math.sin(angle)
    x, y = q[:, 0].clone(), q[:, 1].clone()
    q[:, 0], q[:, 1] = c * x - s * y + shift[0], s * x + c * y + shift[1]
    turn = axis_angle_to_quat(torch.tensor([[0.0, 0.0, 1.0]], dtype=q.dtype), torch.tensor([angle], dtype=q.dtype))
    q[:, 3:7] = quat_mul(turn.expand(len(q), 4), q[:, 3:7])
    return q


def test_pose_distance_is_the_mean_point_error_in_metres():
    a = torch.zeros(1, NUM_POINTS, 3, dtype=torch.float64)
    b = a.clone()
    b[0, 0] = torch.tensor([3.0, 4.0, 0.0])  # one point 5 m off
    b[0, 1, 2] = 2.3  # another 2.3 m higher
    got = pose_distances(torch.cat((a, b)), b)
    assert got[:, 0].tolist() == pytest.approx([(5.0 + 2.3) / NUM_POINTS, 0.0])
    with pytest.raises(ValueError):
        pose_distances(a, a[:, :5])


def test_pose_points_ignore_where_the_character_stands_and_faces(library):
    qpos = clip_grid_qpos(library, library.index("cartwheel"))
    here = pose_points(qpos, library.tree, library.obs_indices)
    there = pose_points(_moved(qpos, 2.1, (4.0, -7.5)), library.tree, library.obs_indices)
    assert torch.allclose(here, there, atol=1e-9)
    # the pelvis sits above the ground origin at its own height, the head above the pelvis when standing
    stand = pose_points(standing_starts(1)[0], library.tree, library.obs_indices)[0]
    assert stand[0, :2].abs().max() < 1e-9 and float(stand[0, 2]) == pytest.approx(float(standing_starts(1)[0][0, 2]))
    assert float(stand[2, 2]) > float(stand[0, 2]) + 0.3


def test_a_clips_kinematic_replay_covers_it_fully_at_eps_near_zero(library, clip_poses):
    """Replayed without physics, turned and moved across the floor, through float32 (as a
    rollout records its states): coverage 1 at 1e-5 m, so at every eps of the grid above 0."""
    eps = feature_eps_grid("pose")
    for cid in ("walk", "cartwheel", "getup_faceup", "spinkick"):
        replay = _moved(clip_grid_qpos(library, library.index(cid)), -0.7, (1.5, 2.0)).float()
        traj = pose_points(replay, library.tree, library.obs_indices)
        assert float(coverage_curve(clip_poses[cid], traj, torch.tensor([1e-5]))) == 1.0, cid
        assert coverage_curve(clip_poses[cid], traj, eps[1:]).min() == 1.0


def test_another_clips_replay_covers_little_over_most_of_the_range(clip_poses):
    eps = feature_eps_grid("pose")
    ids = list(clip_poses)
    curves = torch.stack([coverage_curve(clip_poses[r], clip_poses[t], eps) for r in ids for t in ids if r != t])
    median = curves.median(dim=0).values
    assert float((median < 0.5).double().mean()) > 0.6  # a typical other clip: under half the clip for most eps
    for ground, upright in (("crawl", "run"), ("crawl", "walk")):  # lying down and upright share no pose
        assert coverage_curve(clip_poses[ground], clip_poses[upright], eps).max() <= 0.05
        assert coverage_curve(clip_poses[upright], clip_poses[ground], eps).max() <= 0.05
    for cid in ids:  # and no other clip covers a clip as well as its own replay
        own = curve_auc(eps, coverage_curve(clip_poses[cid], clip_poses[cid], eps))
        assert own == pytest.approx(1.0)
        assert max(curve_auc(eps, coverage_curve(clip_poses[cid], clip_poses[t], eps)) for t in ids if t != cid) < 0.9


def test_the_standing_pose_scores_well_on_standing_like_clips_only(library, clip_poses):
    eps = feature_eps_grid("pose")
    stand = pose_points(standing_starts(1)[0], library.tree, library.obs_indices)
    auc = {cid: curve_auc(eps, coverage_curve(ref, stand, eps)) for cid, ref in clip_poses.items()}
    assert max(auc, key=auc.get) == "walk" and auc["walk"] > 0.5
    head = {cid: float(p[:, 2, 2].min()) for cid, p in clip_poses.items()}  # the head's lowest height (point 2)
    assert all(head[cid] > 0.95 for cid, a in auc.items() if a > 0.3)  # only clips that stay upright score well
    ground = {cid for c, cid in enumerate(library.base_ids) if float(library.min_root_height[c]) < 0.4}
    assert ground == {"crawl", "getup_facedown", "getup_faceup", "roll"}
    assert max(auc[c] for c in ground) < 0.15 and auc["crawl"] == 0.0


def test_replays_as_trajectories_name_their_own_clips(library, clip_poses):
    """Trajectories that start standing and then replay one clip each: every one covers its own
    clip best, so the confusion table is diagonal and top-1 is 1."""
    ids = list(clip_poses)
    stand = pose_points(standing_starts(1)[0], library.tree, library.obs_indices)
    length = max(len(p) for p in clip_poses.values())
    trajs = [torch.cat((stand, p, p[-1:].expand(length - len(p), -1, -1))) for p in clip_poses.values()]
    runs = CaptionRuns(ids, torch.arange(len(ids)), ids, list(clip_poses.values()), torch.stack(trajs, dim=1),
                       torch.zeros(len(ids), dtype=torch.bool), "pose", feature_eps_grid("pose"), {"seed": 0})
    out = skills_result(runs)
    assert out["top1"] == 1.0 and out["fall_rate"] == 0.0
    assert out["confusion"] == {cid: {cid: 1} for cid in ids}
    assert all(out["per_clip"][cid]["best"] == cid and out["per_clip"][cid]["auc"] == 1.0 for cid in ids)
    # the same runs with trajectories 0 and 1 swapped: each now covers the other's clip best
    swapped = torch.stack([trajs[1], trajs[0], *trajs[2:]], dim=1)
    out = skills_result(CaptionRuns(ids, torch.arange(len(ids)), ids, runs.references, swapped, runs.fell, "pose",
                                    runs.eps, {"seed": 0}))
    assert out["confusion"][ids[0]] == {ids[1]: 1} and out["top1"] == pytest.approx((len(ids) - 2) / len(ids))


def test_bootstrap_interval_of_the_auc():
    flat = [torch.full((3,), 0.4), torch.full((5,), 0.8)]
    assert bootstrap_auc_ci(flat) == pytest.approx((0.6, 0.6))  # nothing varies: no width
    g = torch.cat((torch.zeros(100), torch.ones(100)))
    low, high = bootstrap_auc_ci([g], resamples=4000, seed=3)
    half = 1.96 * 0.5 / math.sqrt(200)  # the normal interval of a mean of 200 fair coin flips
    assert low == pytest.approx(0.5 - half, abs=0.015) and high == pytest.approx(0.5 + half, abs=0.015)
    # groups resample on their own: a fixed group shifts the interval, it does not widen it
    low2, high2 = bootstrap_auc_ci([g, torch.full((4,), 0.2)], resamples=4000, seed=3)
    assert (low2, high2) == pytest.approx(((low + 0.2) / 2, (high + 0.2) / 2), abs=0.01)
    assert bootstrap_auc_ci([g], seed=1) == bootstrap_auc_ci([g], seed=1)
    with pytest.raises(PadlError):
        bootstrap_auc_ci([g, torch.zeros(0)])

