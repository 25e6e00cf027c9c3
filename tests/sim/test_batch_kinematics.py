import mujoco
import numpy as np
import torch

from padl.character.layout import BODY_NAMES, default_layout, load_character_model
from padl.character.rotations import quat_rotate
from padl.env.observations import compute_heading_features, compute_key_points, observation_indices
from padl.sim.batch_kinematics import BatchKinematics
from tests.conftest import random_character_qpos


def test_poses_and_features_match_mujoco_and_the_torch_observation(rng):
    m = load_character_model()
    n = 7  # more than one batch of 3 copies
    qpos = random_character_qpos(rng, n, m)
    qvel = rng.normal(size=(n, 37))
    kin = BatchKinematics(copies=3)
    names = [kin.model.body(i).name for i in range(1, 1 + len(BODY_NAMES))]
    assert names == [f"env0/{b}" for b in BODY_NAMES]
    pos, quat, ang_world, feats = kin.compute(qpos, qvel)
    assert feats.shape == (n, 12 + 78 + 18) == (n, kin.num_features)

    d = mujoco.MjData(m)
    for i in range(n):
        d.qpos[:] = qpos[i]
        mujoco.mj_kinematics(m, d)
        assert np.allclose(pos[i], d.xpos[1:18], atol=1e-9)
        assert np.allclose(np.abs(np.einsum("bi,bi->b", quat[i], d.xquat[1:18])), 1.0, atol=1e-9)
        assert np.allclose(ang_world[i], d.xmat[1].reshape(3, 3) @ qvel[i, 3:6], atol=1e-9)

    idx = observation_indices(default_layout())
    q = torch.as_tensor(qpos)
    key = compute_key_points(torch.as_tensor(pos), torch.as_tensor(quat), idx.key_bodies, idx.key_offsets.double())
    ang_world = quat_rotate(q[:, 3:7], torch.as_tensor(qvel[:, 3:6]))
    ref = compute_heading_features(q[:, :3], q[:, 3:7], torch.as_tensor(qvel[:, :3]), ang_world, q[:, 7:], key, idx)
    assert torch.allclose(torch.as_tensor(feats), ref, atol=1e-9)
