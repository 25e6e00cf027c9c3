import torch

from padl.character.mirror import exact_obs_mask, hinge_mirror, mirror_root_and_hinges, observation_mirror
from padl.embedding.checkpoint import read_checkpoint
from padl.embedding.space import default_checkpoint_dir
from padl.env.actions import action_to_pd_targets
from padl.env.observations import observe_state
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.trainer import TrainConfig, make_env


def test_mirrors_are_involutions():
    x = torch.randn(5, 140)
    m = observation_mirror()
    assert torch.equal(m(m(x)), x) and not torch.allclose(m(x), x)
    a = torch.randn(5, 31)
    assert torch.equal(hinge_mirror()(hinge_mirror()(a)), a)
    qpos, qvel = torch.randn(3, 38, dtype=torch.float64), torch.randn(3, 37, dtype=torch.float64)
    q2, v2 = mirror_root_and_hinges(*mirror_root_and_hinges(qpos, qvel))
    assert torch.equal(q2, qpos) and torch.equal(v2, qvel)


def test_the_observation_of_a_mirrored_state_is_the_mirrored_observation():
    """Put characters in clip states (with their velocities) and others in their mirror images:
    the second's observations are the first's mirrored (exactly, but for the props' entries).
    (The dynamics are only near-symmetric: the sword and the shield weigh differently.)"""
    lib = MotionLibrary(load_dataset())
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    sim, env = make_env(TrainConfig(task="skill", num_envs=8), lib, latents)
    with sim:
        g = torch.Generator().manual_seed(1)
        _, _, ref = lib.reference_state_init(4, g)
        mq, mv = mirror_root_and_hinges(ref.qpos, ref.qvel)
        sim.reset(torch.arange(8), torch.cat((ref.qpos, mq)), torch.cat((ref.qvel, mv)))
        obs = observe_state(sim.get_state(), env.obs_indices)
        mirror, exact = observation_mirror(), exact_obs_mask()
        assert exact.sum() == 140 - 6 - 3 - 6
        err = (mirror(obs[:4]) - obs[4:])[:, exact].abs().max()
        assert err < 1e-4, err
        assert (mirror(obs[:4]) - obs[:4])[:, exact].abs().max() > 0.1  # the mirror is not the identity here
        # actions mirror as the hinges they drive (a 3-DoF joint's action is an exponential map)
        a = 0.3 * torch.randn(4, 31, generator=g)
        assert torch.allclose(action_to_pd_targets(hinge_mirror()(a), env.actions),
                              hinge_mirror()(action_to_pd_targets(a, env.actions)), atol=1e-5)
