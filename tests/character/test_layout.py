import mujoco
import numpy as np

from padl.character.layout import (
    BODY_NAMES,
    default_layout,
    hinge_names,
    load_character_model,
    mjcf_path,
)

CONTRACT_BODIES = (
    "pelvis torso head right_upper_arm right_lower_arm right_hand sword left_upper_arm "
    "left_lower_arm shield left_hand right_thigh right_shin right_foot left_thigh left_shin left_foot"
).split()


def test_model_counts_and_names():
    m = load_character_model()
    assert (m.nq, m.nv, m.nu) == (38, 37, 31)
    assert m.nbody == 18  # world + 17
    assert [m.body(i).name for i in range(1, 18)] == CONTRACT_BODIES == list(BODY_NAMES)
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert all(m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE for j in range(1, m.njnt))
    assert [m.joint(j).name for j in range(1, m.njnt)] == list(hinge_names())
    assert abs(m.opt.timestep - 1.0 / 120.0) < 1e-12


def test_hinge_axes_follow_contract():
    m = load_character_model()
    for name in hinge_names():
        axis = m.jnt_axis[m.joint(name).id]
        expected = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}.get(name[-1], [0, 1, 0])
        assert np.allclose(axis, expected), name


def test_offsets_match_the_brief():
    m = load_character_model()
    pos = {n: m.body_pos[m.body(n).id] for n in BODY_NAMES}
    assert np.allclose(pos["torso"], [0, 0, 0.236151])
    assert np.allclose(pos["head"], [0, 0, 0.223894])
    assert np.allclose(pos["right_upper_arm"], [-0.02405, -0.18311, 0.2435])
    assert np.allclose(pos["left_upper_arm"], [-0.02405, 0.18311, 0.2435])
    assert np.allclose(pos["shield"], [0, 0.07, -0.12])
    assert np.allclose(pos["right_thigh"], [0, -0.084887, 0])
    assert np.allclose(pos["right_shin"], [0, 0, -0.421546])
    assert np.allclose(pos["right_foot"], [0, 0, -0.40987])


def test_layout_gains_and_limits():
    layout = default_layout()
    gains = dict(zip(layout.hinge_names, zip(layout.kp, layout.kd)))
    assert gains["abdomen_x"] == (1000.0, 100.0)
    assert gains["neck_z"] == (100.0, 10.0)
    assert gains["left_shoulder_y"] == (400.0, 40.0)
    assert gains["right_elbow"] == (300.0, 30.0)
    assert gains["right_hand_x"] == (100.0, 10.0)
    assert gains["left_hip_z"] == (500.0, 50.0)
    assert gains["right_knee"] == (500.0, 50.0)
    assert gains["left_ankle_y"] == (400.0, 40.0)
    assert np.all(layout.dof_low < layout.dof_high)
    # knees bend one way, elbows the other (forearm forward = negative y rotation)
    knee = layout.hinge_names.index("right_knee")
    elbow = layout.hinge_names.index("left_elbow")
    assert layout.dof_low[knee] == 0 and layout.dof_high[knee] > 3
    assert layout.dof_high[elbow] == 0 and layout.dof_low[elbow] < -3


def test_mjcf_is_inside_the_package():
    assert mjcf_path().is_file()
    assert mjcf_path().parent.name == "character"
