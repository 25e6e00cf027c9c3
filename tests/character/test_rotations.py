import math

import mujoco
import torch

from padl.character import rotations as R
from padl.character.layout import load_character_model


def _random_quats(rng, n):
    q = torch.as_tensor(rng.normal(size=(n, 4)))
    return R.quat_normalize(q)


def _same_rotation(a, b, atol=1e-9):
    return torch.minimum((a - b).abs().amax(-1), (a + b).abs().amax(-1)).max() < atol


def test_quat_rotate_matches_matrix(rng):
    q = _random_quats(rng, 50)
    v = torch.as_tensor(rng.normal(size=(50, 3)))
    expected = (R.quat_to_matrix(q) @ v[..., None]).squeeze(-1)
    assert torch.allclose(R.quat_rotate(q, v), expected, atol=1e-12)
    assert torch.allclose(R.quat_rotate_inverse(q, R.quat_rotate(q, v)), v, atol=1e-12)


def test_quarter_turn_about_z_by_hand():
    q = torch.tensor([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)], dtype=torch.float64)
    assert torch.allclose(R.quat_rotate(q, torch.tensor([1.0, 0, 0], dtype=torch.float64)),
                          torch.tensor([0.0, 1, 0], dtype=torch.float64), atol=1e-12)
    assert abs(R.heading_angle(q).item() - math.pi / 2) < 1e-12


def test_exp_map_round_trip(rng):
    v = torch.as_tensor(rng.uniform(-1, 1, size=(200, 3))) * 2.5  # angles below pi
    v = v[v.norm(dim=-1) < math.pi - 1e-3]
    assert torch.allclose(R.quat_to_exp_map(R.exp_map_to_quat(v)), v, atol=1e-9)
    tiny = torch.tensor([[1e-10, 0.0, 0.0]], dtype=torch.float64)
    assert torch.allclose(R.exp_map_to_quat(tiny), torch.tensor([[1.0, 5e-11, 0, 0]], dtype=torch.float64))


def test_xyz_hinge_decomposition_is_exact_on_random_rotations(rng):
    q = _random_quats(rng, 1000)
    angles = R.quat_to_xyz_hinges(q)
    assert angles[:, 1].abs().max() <= math.pi / 2 + 1e-12
    assert _same_rotation(R.xyz_hinges_to_quat(angles), q, atol=1e-9)


def test_xyz_hinges_recovered_in_principal_range(rng):
    a = torch.as_tensor(rng.uniform([-3, -1.5, -3], [3, 1.5, 3], size=(500, 3)))
    assert torch.allclose(R.quat_to_xyz_hinges(R.xyz_hinges_to_quat(a)), a, atol=1e-9)


def test_hinge_composition_matches_mujoco(rng):
    """MuJoCo composes a body's hinges x, then y, then z exactly as xyz_hinges_to_quat."""
    m = load_character_model()
    d = mujoco.MjData(m)
    for _ in range(20):
        a = rng.uniform(-1.0, 1.0, size=3)
        d.qpos[:] = 0
        d.qpos[3] = 1
        d.qpos[7:10] = a  # abdomen x, y, z
        mujoco.mj_kinematics(m, d)
        torso = torch.as_tensor(d.xquat[m.body("torso").id].copy())
        assert _same_rotation(R.xyz_hinges_to_quat(torch.as_tensor(a)), torso, atol=1e-9)


def test_tan_norm_shortcuts_match_quaternion_path(rng):
    a = torch.as_tensor(rng.uniform(-3, 3, size=(100, 3)))
    assert torch.allclose(R.xyz_hinges_to_tan_norm(a), R.quat_to_tan_norm(R.xyz_hinges_to_quat(a)), atol=1e-12)
    t = torch.as_tensor(rng.uniform(-3, 3, size=100))
    assert torch.allclose(R.y_hinge_to_tan_norm(t), R.quat_to_tan_norm(R.y_hinge_to_quat(t)), atol=1e-12)
    ident = R.quat_to_tan_norm(torch.tensor([1.0, 0, 0, 0]))
    assert torch.equal(ident, torch.tensor([1.0, 0, 0, 0, 0, 1]))


def test_matrix_to_quat_round_trip(rng):
    q = _random_quats(rng, 500)
    q = torch.where(q[:, :1] < 0, -q, q)
    assert torch.allclose(R.matrix_to_quat(R.quat_to_matrix(q)), q, atol=1e-9)
    # 180-degree turns, where w = 0
    flips = torch.eye(4, dtype=torch.float64)[1:]
    assert _same_rotation(R.matrix_to_quat(R.quat_to_matrix(flips)), flips)


def test_heading_ignores_tilt():
    yaw = R.axis_angle_to_quat(torch.tensor([0.0, 0, 1], dtype=torch.float64), torch.tensor(0.7, dtype=torch.float64))
    pitch = R.axis_angle_to_quat(torch.tensor([0.0, 1, 0], dtype=torch.float64), torch.tensor(0.4, dtype=torch.float64))
    assert abs(R.heading_angle(R.quat_mul(yaw, pitch)).item() - 0.7) < 1e-12
    h = R.heading_quat(R.quat_mul(yaw, pitch))
    assert _same_rotation(h, yaw)
