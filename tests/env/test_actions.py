import math

import torch

from padl.character.layout import default_layout
from padl.env.actions import action_to_pd_targets, make_action_mapping

LAYOUT = default_layout()
MAP = make_action_mapping(LAYOUT)
NAMES = LAYOUT.hinge_names


def test_zero_action_is_default_pose_and_half_bent_hinges():
    t = action_to_pd_targets(torch.zeros(1, 31), MAP)[0]
    for i, name in enumerate(NAMES):
        if name in ("right_elbow", "left_elbow", "right_knee", "left_knee"):
            assert t[i] == 0.5 * (LAYOUT.dof_low[i] + LAYOUT.dof_high[i])
        else:
            assert t[i] == 0.0


def test_one_dof_joints_span_their_range():
    knee = NAMES.index("right_knee")
    a = torch.zeros(3, 31)
    a[0, knee], a[1, knee], a[2, knee] = -1.0, 1.0, 5.0
    t = action_to_pd_targets(a, MAP)
    assert t[0, knee] == LAYOUT.dof_low[knee]
    assert abs(t[1, knee].item() - LAYOUT.dof_high[knee]) < 1e-6
    assert abs(t[2, knee].item() - LAYOUT.dof_high[knee]) < 1e-6  # clipped


def test_single_axis_exp_map_is_that_hinge():
    hip_y = NAMES.index("left_hip_y")
    scale = MAP.exp_scale[[n for n, _, s in LAYOUT.joint_dof_slices if s == 3].index("left_hip")].item()
    assert abs(scale - 2.57) < 1e-6  # largest limit of the hip hinges
    a = torch.zeros(1, 31)
    a[0, hip_y] = -0.4
    t = action_to_pd_targets(a, MAP)[0]
    assert abs(t[hip_y].item() + 0.4 * scale) < 1e-6
    assert torch.count_nonzero(t[hip_y - 1 : hip_y + 2]) == 1


def test_targets_stay_in_range_for_any_action():
    g = torch.Generator().manual_seed(0)
    t = action_to_pd_targets(3.0 * torch.randn(500, 31, generator=g), MAP)
    low = torch.as_tensor(LAYOUT.dof_low, dtype=torch.float32)
    high = torch.as_tensor(LAYOUT.dof_high, dtype=torch.float32)
    assert torch.all(t >= low - 1e-6) and torch.all(t <= high + 1e-6)
    assert torch.isfinite(t).all()


def test_exp_map_with_two_axes_decomposes_exactly():
    from padl.character.rotations import exp_map_to_quat, xyz_hinges_to_quat

    neck = NAMES.index("neck_x")
    a = torch.zeros(1, 31, dtype=torch.float64)
    a[0, neck : neck + 3] = torch.tensor([0.3, 0.2, 0.0], dtype=torch.float64)
    t = action_to_pd_targets(a, MAP)[0, neck : neck + 3]
    q_target = xyz_hinges_to_quat(t)
    q_expected = exp_map_to_quat(a[0, neck : neck + 3] * MAP.exp_scale[1].double())
    assert torch.allclose(q_target, q_expected, atol=1e-9) or torch.allclose(q_target, -q_expected, atol=1e-9)
    assert abs(MAP.exp_scale[1].item() - 1.0) < 1e-6 and t.abs().max() < math.pi / 2


def test_default_pose_offset_keeps_hinges_straight_at_zero_and_reaches_the_largest_limit():
    mapping = make_action_mapping(LAYOUT, "default_pose")
    assert torch.equal(action_to_pd_targets(torch.zeros(1, 31), mapping), torch.zeros(1, 31))
    knee, elbow = NAMES.index("right_knee"), NAMES.index("right_elbow")
    a = torch.zeros(3, 31)
    a[0, knee], a[1, knee], a[2, elbow] = 0.5, -1.0, -1.0
    t = action_to_pd_targets(a, mapping)
    # knees bend over [0, pi], elbows over [-pi, 0]: |a| = 1 is a full bend
    assert abs(LAYOUT.dof_low[knee]) < 1e-6 and abs(LAYOUT.dof_high[knee] - 3.14) < 0.01
    assert abs(t[0, knee].item() - 0.5 * LAYOUT.dof_high[knee]) < 1e-6
    assert t[1, knee] == 0.0  # the other way is clipped at the limit
    assert abs(t[2, elbow].item() - LAYOUT.dof_low[elbow]) < 1e-6 and LAYOUT.dof_low[elbow] < -3.0
    # 3-DoF joints are the same under both offsets
    b = 0.3 * torch.randn(4, 31, generator=torch.Generator().manual_seed(0))
    both = [action_to_pd_targets(b, m) for m in (MAP, mapping)]
    assert torch.allclose(both[0][:, MAP.three_dof], both[1][:, MAP.three_dof])
    try:
        make_action_mapping(LAYOUT, "sideways")
    except ValueError:
        pass
    else:
        raise AssertionError("an unknown offset must be refused")


def test_pd_targets_to_actions_inverts_the_mapping_inside_the_ranges():
    from padl.env.actions import pd_targets_to_actions

    g = torch.Generator().manual_seed(0)
    for offset in ("mid_range", "default_pose"):
        mapping = make_action_mapping(LAYOUT, offset)
        low, high = mapping.low.double(), mapping.high.double()
        # inside the ranges, away from the x-y-z decomposition's gimbal-lock branch switch
        targets = low + (high - low) * (0.05 + 0.9 * torch.rand(64, 31, generator=g, dtype=torch.float64))
        targets[:, mapping.three_dof[:, 1]] = targets[:, mapping.three_dof[:, 1]].clamp(-1.3, 1.3)
        actions = pd_targets_to_actions(targets, mapping)
        assert torch.allclose(action_to_pd_targets(actions, mapping), targets, atol=1e-9)
    zero = pd_targets_to_actions(torch.zeros(1, 31, dtype=torch.float64), make_action_mapping(LAYOUT, "default_pose"))
    assert torch.allclose(zero, torch.zeros(1, 31, dtype=torch.float64), atol=1e-12)
