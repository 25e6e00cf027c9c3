import pytest
import torch

from padl.env.skill_env import SkillEnv, SkillEnvConfig, paper_env_config
from padl.errors import PadlError
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.sim import SimConfig, make_simulator


def _latents():
    from padl.embedding.checkpoint import read_checkpoint
    from padl.embedding.space import default_checkpoint_dir

    return read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]


def test_episodes_rsi_latents_and_termination():
    library = MotionLibrary(load_dataset())
    latents = _latents()
    with make_simulator(SimConfig(num_envs=6)) as sim:
        env = SkillEnv(sim, library, latents, SkillEnvConfig(episode_s=0.5, rsi_prob=1.0),
                       torch.Generator().manual_seed(3))
        obs = env.reset()
        assert obs.shape == (6, env.obs_size) == (6, 140 + 128)
        assert torch.allclose(obs[:, 140:], latents[env.clips].float())
        # RSI: the simulator starts where the reference clip is
        state = sim.get_state()
        assert (state.root_pos[:, 2] > 0.05).all()
        truncations = terminations = 0
        for _ in range(40):
            step = env.step(torch.zeros(6, env.action_size))
            assert torch.equal(step.latents, latents[step.clips].float())
            assert not (step.terminated & step.truncated).any()
            truncations += int(step.truncated.sum())
            terminations += int(step.terminated.sum())
            assert (env.steps <= env.max_steps).all()
            # the next observation carries each environment's (possibly new) latent
            assert torch.allclose(step.obs[:, 140:], latents[env.clips].float())
        assert env.max_steps == 15
        assert truncations + terminations > 6  # episodes ended and restarted
        assert terminations > 0  # the zero action does not keep the character up


def test_perturb_latents_by_hand():
    from padl.env.skill_env import perturb_latents

    z = torch.tensor([[1.0, 0.0, 0.0, 0.0], [0.0, 0.6, 0.8, 0.0]])
    e = torch.tensor([[0.0, 2.0, 0.0, 0.0], [1.0, 0.0, 0.0, -1.0]])
    out = perturb_latents(z, e, 0.5)  # z + 0.5 e / 2
    assert torch.allclose(out[0], torch.tensor([1.0, 0.5, 0.0, 0.0]) / 1.25 ** 0.5)
    assert torch.allclose(out[1], torch.tensor([0.25, 0.6, 0.8, -0.25]) / 1.125 ** 0.5)
    assert torch.equal(perturb_latents(z, e, 0.0), z)
    # in 128-D with Gaussian e the cosine to z is about 1 / sqrt(1 + scale^2)
    big = torch.nn.functional.normalize(torch.randn(2000, 128, generator=torch.Generator().manual_seed(0)), dim=-1)
    cos = (perturb_latents(big, torch.randn(2000, 128, generator=torch.Generator().manual_seed(1)), 0.75) * big).sum(-1)
    assert abs(cos.mean().item() - 0.8) < 0.02


def test_latent_noise_perturbs_the_policys_z_per_episode_not_the_discriminators():
    library = MotionLibrary(load_dataset())
    latents = _latents().float()
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = SkillEnv(sim, library, latents, SkillEnvConfig(episode_s=0.3, rsi_prob=1.0, latent_noise=0.5),
                       torch.Generator().manual_seed(3))
        obs = env.reset()
        z = obs[:, 140:]
        assert torch.allclose(z.norm(dim=-1), torch.ones(4))
        cos = (z * latents[env.clips]).sum(-1)
        assert (cos < 0.99).all() and (cos > 0.6).all()  # near the clip's z, not it
        renewed = 0
        for _ in range(12):
            clips_before, z_before = env.clips.clone(), env.obs_latents.clone()
            step = env.step(torch.zeros(4, env.action_size))
            assert torch.equal(step.latents, latents[step.clips])  # the discriminator's z: the clip's
            assert torch.equal(step.pre_reset_obs[:, 140:], z_before)  # fixed within an episode
            done = step.terminated | step.truncated
            assert torch.equal(env.obs_latents[~done], z_before[~done])  # kept where no episode ended
            assert torch.equal(step.obs[:, 140:], env.obs_latents)
            assert not torch.isclose(env.obs_latents[done], z_before[done]).all(-1).any()  # redrawn
            renewed += int(done.sum())
            assert torch.equal(env.clips[~done], clips_before[~done])
        assert renewed >= 4
    for bad in (-0.1, float("inf"), float("nan")):
        with pytest.raises(PadlError, match="latent_noise"):
            SkillEnvConfig(latent_noise=bad)


def test_clip_fall_height_follows_each_clips_lowest_pelvis():
    library = MotionLibrary(load_dataset())
    latents = _latents()
    walk, roll = library.index("walk"), library.index("roll")
    with make_simulator(SimConfig(num_envs=2)) as sim:
        env = SkillEnv(sim, library, latents, SkillEnvConfig())
        paper = SkillEnv(sim, library, latents, paper_env_config())
    low = library.min_root_height
    assert 0.1 < low[roll] < 0.3 < 0.8 < low[walk]  # the roll goes low, the walk does not
    assert env._clip_fall_height[walk] == 0.3
    assert abs(env._clip_fall_height[roll].item() - (low[roll].item() - 0.1)) < 1e-6
    assert (paper._clip_fall_height == 0.3).all()
    assert env.actions.one_mid.abs().max() == 0 and paper.actions.one_mid.abs().min() > 1.0


def test_presets_choose_network_and_environment_rules():
    from padl.rl.trainer import preset_config

    cpu, paper = preset_config("cpu", task="facing"), preset_config("paper")
    assert cpu.task == "facing" and cpu.network.hidden == (256, 256) and cpu.env.action_offset == "default_pose"
    assert paper.network.hidden == (1024, 1024, 512) and paper.env == paper_env_config()
    assert paper.ppo.bf16 is False and cpu.ppo.bf16 is None  # None: bfloat16 where the CPU has it


def test_tracking_reward_compares_the_pose_with_the_clip_at_the_episode_phase():
    import math

    library = MotionLibrary(load_dataset())
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = SkillEnv(sim, library, _latents(), SkillEnvConfig(rsi_prob=1.0), torch.Generator().manual_seed(5))
        env.reset()
        state = sim.get_state()
        # right after a reference-state reset the character is the clip at its start time
        r = env.tracking_reward(state, env.clips, env.steps)
        assert torch.allclose(r, torch.ones(4), atol=1e-4)
        state.dof_pos[1, 3] += 0.1
        assert abs(env.tracking_reward(state, env.clips, env.steps)[1].item() - math.exp(-2.0 * 0.01)) < 1e-3
        # one control step later the reference has moved on: comparing against it at phase 0 differs
        later = env.tracking_reward(state, env.clips, env.steps + 15)
        assert (later[[0, 2, 3]] < 0.999).all()
        env.tracked[2] = False  # an episode that started standing has no reference
        assert env.tracking_reward(state, env.clips, env.steps)[2] == 0


def test_tracking_reward_root_velocity_share():
    import math

    from padl.character.rotations import axis_angle_to_quat, quat_mul

    library = MotionLibrary(load_dataset())
    walk = library.index("walk")
    cfg = SkillEnvConfig(rsi_prob=1.0, track_root_vel_weight=0.4, track_root_vel_scale=2.0)
    with make_simulator(SimConfig(num_envs=2)) as sim:
        env = SkillEnv(sim, library, _latents(), cfg, torch.Generator().manual_seed(3))
        env.reset()
        env.clips[:], env.ref_start[:], env.tracked[:] = walk, 0.2, True
        ref = library.state(env.clips, env.ref_start)
        state = sim.get_state()
        state.dof_pos[:] = ref.qpos[:, 7:].float()
        state.root_quat[:] = ref.qpos[:, 3:7].float()
        state.root_lin_vel[:] = ref.root_lin_vel.float()
        assert torch.allclose(env.tracking_reward(state, env.clips, env.steps), torch.ones(2), atol=1e-5)
        # standing still where the clip walks on: the velocity share pays exp(-2 |v_ref|^2)
        speed2 = ref.root_lin_vel[0, :2].square().sum().item()
        assert speed2 > 0.5  # the walk clip moves at about 1 m/s
        state.root_lin_vel[0] = 0.0
        # the same motion with the whole character turned about z: the velocity term is unchanged
        turn = axis_angle_to_quat(torch.tensor([0.0, 0.0, 1.0]), torch.tensor(1.0))
        state.root_quat[1] = quat_mul(turn, state.root_quat[1])
        c, s = math.cos(1.0), math.sin(1.0)
        vx, vy = state.root_lin_vel[1, 0].item(), state.root_lin_vel[1, 1].item()
        state.root_lin_vel[1, 0], state.root_lin_vel[1, 1] = c * vx - s * vy, s * vx + c * vy
        r = env.tracking_reward(state, env.clips, env.steps)
        assert abs(r[0].item() - (0.6 + 0.4 * math.exp(-2.0 * speed2))) < 1e-4
        assert abs(r[1].item() - 1.0) < 1e-4


def test_tracking_reward_root_velocity_toward_the_block():
    import math

    from padl.env.tasks.tasks import make_task
    from padl.sim import BlockConfig, SceneConfig

    library = MotionLibrary(load_dataset())
    walk = library.index("walk")
    cfg = SkillEnvConfig(rsi_prob=1.0, track_root_vel_weight=1.0, track_root_vel_scale=2.0,
                         track_root_vel_toward_goal=True)
    scene = SceneConfig(blocks=[BlockConfig("red", (3.0, 0.0))])
    with make_simulator(SimConfig(num_envs=3), scene) as sim:
        env = SkillEnv(sim, library, _latents(), cfg, torch.Generator().manual_seed(3), make_task("location", 3))
        env.reset()
        env.clips[:], env.ref_start[:], env.tracked[:] = walk, 0.2, True
        ref = library.state(env.clips, env.ref_start)
        speed = ref.root_lin_vel[0, :2].norm().item()
        state = sim.get_state()
        state.root_pos[:, :2] = 0.0
        state.object_pos[:, 0, :2] = torch.tensor([[3.0, 4.0], [0.0, -2.0], [-5.0, 0.0]])
        # env 0 walks at the clip's speed straight at its block, env 1 the same speed across (+x),
        # env 2 stands: whatever the character's or the clip's heading
        state.root_lin_vel[:, 2] = 0.0
        state.root_lin_vel[0, :2] = torch.tensor([0.6, 0.8]) * speed
        state.root_lin_vel[1, :2] = torch.tensor([1.0, 0.0]) * speed
        state.root_lin_vel[2, :2] = 0.0
        r = env.tracking_reward(state, env.clips, env.steps)
        expect = [1.0, math.exp(-2.0 * 2 * speed**2), math.exp(-2.0 * speed**2)]
        assert r.tolist() == pytest.approx(expect, abs=1e-4)
    # the skill task has no block: with the switch the reward is the clip-direction one
    plain = SkillEnvConfig(rsi_prob=1.0, track_root_vel_weight=1.0, track_root_vel_scale=2.0)
    rewards = []
    for c in (cfg, plain):
        with make_simulator(SimConfig(num_envs=2)) as sim:
            env = SkillEnv(sim, library, _latents(), c, torch.Generator().manual_seed(3))
            env.reset()
            state = sim.get_state()
            state.root_lin_vel[:, 0] += 0.7
            rewards.append(env.tracking_reward(state, env.clips, env.steps))
    assert torch.equal(rewards[0], rewards[1]) and (rewards[0] < 0.99).all()


def test_tracking_stops_at_the_end_of_a_clip_that_does_not_loop():
    library = MotionLibrary(load_dataset())
    kick = library.index("kick")
    assert not library.loop[kick]
    with make_simulator(SimConfig(num_envs=1)) as sim:
        env = SkillEnv(sim, library, _latents(), SkillEnvConfig(rsi_prob=1.0))
        env.reset()
        env.clips[0], env.ref_start[0], env.tracked[0] = kick, 0.0, True
        state = sim.get_state()
        end = int(library.duration[kick] / sim.control_dt)
        assert env.tracking_reward(state, env.clips, torch.tensor([end - 1]))[0] > 0
        assert env.tracking_reward(state, env.clips, torch.tensor([end + 2]))[0] == 0
