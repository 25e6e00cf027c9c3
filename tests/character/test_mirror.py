"""The left-right mirror: its own inverse on every built-in clip, and the reflected forward
kinematics of the skeleton's bodies, left and right swapped."""

import mujoco
import numpy as np
import pytest
import torch

from padl.character.kinematics import forward_kinematics, kinematic_tree
from padl.character.layout import BODY_NAMES, hinge_names, load_character_model
from padl.character.mirror import PROPS, body_mirror_map, hinge_mirror_map, mirror_qpos, mirror_qvel
from padl.motion.dataset import load_dataset

DATASET = load_dataset()
REFLECT = np.diag([1.0, -1.0, 1.0])


def _clip_qpos(clip_id: str) -> np.ndarray:
    return DATASET.load_clip(clip_id).qpos.astype(np.float64)


def test_the_hinge_map_swaps_sides_and_flips_roll_and_yaw():
    src, sign = hinge_mirror_map()
    names = hinge_names()
    pairs = {names[i]: (names[s], g) for i, (s, g) in enumerate(zip(src, sign))}
    assert pairs["left_hip_x"] == ("right_hip_x", -1.0) and pairs["right_hip_y"] == ("left_hip_y", 1.0)
    assert pairs["abdomen_z"] == ("abdomen_z", -1.0) and pairs["left_knee"] == ("right_knee", 1.0)
    assert pairs["right_hand_x"] == ("right_hand_x", -1.0) and pairs["right_hand_y"] == ("right_hand_y", 1.0)
    assert [BODY_NAMES[b] for b in body_mirror_map()][:7] == ["pelvis", "torso", "head", "left_upper_arm",
                                                             "left_lower_arm", "left_hand", "sword"]


@pytest.mark.parametrize("clip_id", [c.id for c in DATASET.clips])
def test_mirroring_a_clip_twice_gives_it_back_and_reflects_its_bodies(clip_id):
    qpos = _clip_qpos(clip_id)
    mirrored = mirror_qpos(qpos)
    assert np.array_equal(mirror_qpos(mirrored), qpos)
    tree = kinematic_tree(load_character_model())
    pos, rot = forward_kinematics(torch.as_tensor(qpos), tree)
    mpos, mrot = forward_kinematics(torch.as_tensor(mirrored), tree)
    swap = body_mirror_map()
    skeleton = [i for i, b in enumerate(BODY_NAMES) if b not in PROPS]
    expected = pos.numpy()[:, swap] @ REFLECT  # body b of the mirror image = the reflection of its counterpart
    assert np.abs(mpos.numpy()[:, skeleton] - expected[:, skeleton]).max() < 1e-5
    # orientations too, except the hands (the right wrist has no counterpart) and the props
    rigid = [i for i in skeleton if not BODY_NAMES[i].endswith("_hand")]
    expected_rot = REFLECT @ rot.numpy()[:, swap] @ REFLECT
    assert np.abs(mrot.numpy()[:, rigid] - expected_rot[:, rigid]).max() < 1e-6


def test_mirrored_velocities_are_the_velocities_of_the_mirrored_motion():
    model = load_character_model()
    qpos = _clip_qpos("spinkick")
    dt = 1 / 30
    for f in range(0, len(qpos) - 1, 7):
        vel, mvel = np.zeros(model.nv), np.zeros(model.nv)
        mujoco.mj_differentiatePos(model, vel, dt, qpos[f], qpos[f + 1])
        mujoco.mj_differentiatePos(model, mvel, dt, mirror_qpos(qpos[f]), mirror_qpos(qpos[f + 1]))
        assert np.abs(mirror_qvel(vel) - mvel).max() < 1e-9


def test_numpy_and_torch_batches_of_any_shape_agree():
    qpos = _clip_qpos("walk")[:12].reshape(3, 4, -1)
    qvel = np.random.default_rng(0).normal(size=(3, 4, 37))
    assert np.allclose(mirror_qpos(torch.as_tensor(qpos)).numpy(), mirror_qpos(qpos))
    assert np.array_equal(mirror_qvel(mirror_qvel(qvel)), qvel)
    assert torch.equal(mirror_qvel(torch.as_tensor(qvel)), torch.as_tensor(mirror_qvel(qvel)))
    assert mirror_qpos(qpos.astype(np.float32)).dtype == np.float32
    with pytest.raises(ValueError, match="38 columns"):
        mirror_qpos(qvel)


def _clip_states(n: int, seed: int = 0):
    from padl.motion.library import MotionLibrary

    library = MotionLibrary(DATASET)
    gen = torch.Generator().manual_seed(seed)
    _, _, ref = library.reference_state_init(n, gen, library.sample_clips(n, gen))
    return ref.qpos, ref.qvel


def test_the_mirrored_observation_is_the_observation_of_the_mirrored_state():
    from padl.character.observation import mirrored_observation, observation_indices, observe_state
    from padl.sim import SimConfig, make_simulator

    qpos, qvel = _clip_states(24)
    with make_simulator(SimConfig(num_envs=24, threads=1)) as sim:
        idx = observation_indices(sim.layout)
        sim.reset(torch.arange(24), qpos, qvel)
        computed = mirrored_observation(sim.get_state(), idx, kinematic_tree(load_character_model()))
        sim.reset(torch.arange(24), mirror_qpos(qpos), mirror_qvel(qvel))
        simulated = observe_state(sim.get_state(), idx)
    assert computed.shape == (24, 140)
    assert (computed - simulated).abs().max() < 1e-5
    # the props stay in their hands: the sword's tip (122 + 3 * 4) is not the left hand's reflection
    assert (computed[:, 134:137] - simulated[:, 134:137]).abs().max() < 1e-5


@pytest.mark.parametrize("offset", ["default_pose", "mid_range"])
def test_a_mirrored_action_drives_the_mirrored_pd_targets(offset):
    from padl.character.layout import default_layout
    from padl.character.mirror import mirror_hinges
    from padl.env.actions import action_to_pd_targets, make_action_mapping

    mapping = make_action_mapping(default_layout(), offset)
    actions = torch.randn(64, 31, generator=torch.Generator().manual_seed(3)) * 0.7
    mirrored = action_to_pd_targets(mirror_hinges(actions), mapping)
    assert torch.allclose(mirrored, mirror_hinges(action_to_pd_targets(actions, mapping)), atol=1e-5)
    assert torch.equal(mirror_hinges(mirror_hinges(actions)), actions)
    assert not torch.allclose(mirror_hinges(actions), actions)
