import mujoco
import numpy as np
import torch

from padl.character.kinematics import forward_kinematics, kinematic_tree
from padl.character.layout import load_character_model
from padl.character.rotations import matrix_to_quat
from tests.conftest import random_character_qpos


def test_fk_matches_mujoco_on_random_poses(rng):
    m = load_character_model()
    d = mujoco.MjData(m)
    qpos = random_character_qpos(rng, 25, m)
    xpos, xquat = [], []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        xpos.append(d.xpos[1:].copy())
        xquat.append(d.xquat[1:].copy())
    pos, rot = forward_kinematics(torch.as_tensor(qpos), kinematic_tree(m))
    assert torch.allclose(pos, torch.as_tensor(np.array(xpos)), atol=1e-9)
    quat = matrix_to_quat(rot)
    ref = torch.as_tensor(np.array(xquat))
    err = torch.minimum((quat - ref).abs().amax(-1), (quat + ref).abs().amax(-1))
    assert err.max() < 1e-9


def test_fk_default_pose_by_hand():
    m = load_character_model()
    q = torch.zeros(1, 38, dtype=torch.float64)
    q[0, 2] = 1.0
    q[0, 3] = 1.0
    pos, rot = forward_kinematics(q, kinematic_tree(m))
    right_hand = pos[0, 5]
    # pelvis -> torso -> shoulder -> elbow -> wrist offsets summed
    expected = torch.tensor([-0.02405, -0.18311, 1.0 + 0.236151 + 0.2435 - 0.274788 - 0.258947], dtype=torch.float64)
    assert torch.allclose(right_hand, expected, atol=1e-12)
    assert torch.allclose(rot, torch.eye(3, dtype=torch.float64).expand_as(rot))
