import torch

from padl.env.humanoid_env import HumanoidEnv, compute_fallen
from padl.sim import SimConfig, make_simulator


def test_compute_fallen_by_hand():
    height = torch.tensor([0.9, 0.2, 0.9, 0.9])
    contact = torch.zeros(4, 3, dtype=torch.bool)
    contact[2, 0] = True  # a foot
    contact[3, 2] = True  # the head
    non_foot = torch.tensor([False, True, True])
    assert compute_fallen(height, contact, non_foot, 0.3, True).tolist() == [False, True, False, True]
    assert compute_fallen(height, contact, non_foot, 0.3, False).tolist() == [False, True, False, False]


def test_env_steps_and_resets_fallen_characters(sim_backend):
    with make_simulator(SimConfig(num_envs=4, backend=sim_backend)) as sim:
        env = HumanoidEnv(sim)
        obs = env.reset()
        assert obs.shape == (4, env.obs_size) == (4, 140)
        g = torch.Generator().manual_seed(0)
        falls = 0
        for _ in range(90):
            result = env.step(torch.randn(4, env.action_size, generator=g))
            assert torch.isfinite(result.obs).all()
            if result.fallen.any():
                falls += int(result.fallen.sum())
                # fallen environments start again standing: the observation says so
                assert torch.allclose(result.obs[result.fallen, 0], torch.tensor(0.89))
                assert (result.state.root_pos[result.fallen, 2] < 0.3).any() or result.state.body_contact[
                    result.fallen
                ][:, env._non_foot].any()
        assert falls > 0  # strong random actions topple the character


def test_env_resets_an_environment_the_physics_restarted(sim_backend):
    from padl.character.layout import QPOS_SIZE, default_qpos
    from padl.sim import SimConfig, make_simulator

    with make_simulator(SimConfig(num_envs=4, backend=sim_backend)) as sim:
        env = HumanoidEnv(sim)
        env.reset()
        qvel = torch.zeros(1, QPOS_SIZE - 1, dtype=torch.float64)
        qvel[0, 20] = 1e11
        sim.reset(torch.tensor([0]), torch.as_tensor(default_qpos()).unsqueeze(0), qvel)
        out = env.step(torch.zeros(4, env.action_size))
        assert out.fallen.tolist() == [True, False, False, False]
        assert out.state.unstable.tolist() == [True, False, False, False]


def test_compute_fallen_with_ase_contact_height_and_per_env_pelvis_threshold():
    mask = torch.tensor([True, True, False])  # bodies 0, 1 count; body 2 is a foot
    contact = torch.tensor([[False, True, True], [False, True, False], [False, False, False]])
    heights = torch.tensor([[0.9, 0.5, 0.0], [0.9, 0.1, 0.0], [0.25, 0.9, 0.0]])
    root = heights[:, 0]
    # the rule: any non-foot contact falls
    assert compute_fallen(root, contact, mask, 0.3, True).tolist() == [True, True, True]
    # ASE's: only while a non-foot body is below 0.15 m (row 0's body 1 touches but is at 0.5 m)
    assert compute_fallen(root, contact, mask, 0.3, True, heights, 0.15).tolist() == [False, True, True]
    # per-environment pelvis thresholds (a crawl clip may go lower)
    low = torch.tensor([0.3, 0.3, 0.2])
    assert compute_fallen(root, contact, mask, low, True, heights, 0.15).tolist() == [False, True, False]
