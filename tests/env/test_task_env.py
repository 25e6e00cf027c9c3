import pytest
import torch

from padl.env.task_env import EnvConfig, TaskEnv, TrackingConfig
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.recipe import resolve_config
from padl.sim import SimConfig, make_simulator


def _latents():
    from padl.checkpoint import read_checkpoint
    from padl.embedding.space import default_checkpoint_dir

    return read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]


def test_episodes_rsi_latents_and_termination(sim_backend):
    library = MotionLibrary(load_dataset())
    latents = _latents()
    n = 4
    with make_simulator(SimConfig(num_envs=n, backend=sim_backend)) as sim:
        env = TaskEnv(sim, library, latents, EnvConfig(episode_s=0.5, rsi_prob=1.0),
                       torch.Generator().manual_seed(3))
        obs = env.reset()
        assert obs.shape == (n, env.obs_size) == (n, 140 + 128)
        assert torch.allclose(obs[:, 140:], latents[env.clips].float())
        # RSI: the simulator starts where the reference clip is
        state = sim.get_state()
        assert (state.root_pos[:, 2] > 0.05).all()
        truncations = terminations = 0
        for _ in range(40):
            step = env.step(torch.zeros(n, env.action_size))
            assert torch.equal(step.latents, latents[step.clips].float())
            assert not (step.terminated & step.truncated).any()
            truncations += int(step.truncated.sum())
            terminations += int(step.terminated.sum())
            assert (env.steps <= env.max_steps).all()
            # the next observation carries each environment's (possibly new) latent
            assert torch.allclose(step.obs[:, 140:], latents[env.clips].float())
        assert env.max_steps == 15
        assert truncations + terminations > n  # episodes ended and restarted
        assert terminations > 0  # the zero action does not keep the character up


def test_clip_fall_height_follows_each_clips_lowest_pelvis():
    library = MotionLibrary(load_dataset())
    latents = _latents()
    walk, roll = library.index("walk"), library.index("roll")
    with make_simulator(SimConfig(num_envs=2)) as sim:
        env = TaskEnv(sim, library, latents, EnvConfig())
        paper = TaskEnv(sim, library, latents, resolve_config(preset="paper").env)
    low = library.min_root_height
    assert 0.1 < low[roll] < 0.3 < 0.8 < low[walk]  # the roll goes low, the walk does not
    assert env._clip_fall_height[walk] == 0.3
    assert abs(env._clip_fall_height[roll].item() - (low[roll].item() - 0.1)) < 1e-6
    assert (paper._clip_fall_height == 0.3).all()
    assert env.actions.one_mid.abs().max() == 0 and paper.actions.one_mid.abs().min() > 1.0


def test_presets_and_recipes_resolve_in_order():
    from padl.errors import PadlError

    cpu, paper = resolve_config(task="facing"), resolve_config(preset="paper")
    assert cpu.task == "facing" and cpu.network.hidden == (256, 256) and cpu.env.action_offset == "default_pose"
    assert paper.network.hidden == (1024, 1024, 512) == paper.network.disc_hidden
    assert (paper.env.fall_contact_height, paper.env.clip_fall_height, paper.env.action_offset) == (None, False, "mid_range")
    assert paper.network.bf16 is False and cpu.network.bf16 is None  # None: bfloat16 where the CPU has it
    strike = resolve_config("strike", overrides=["ppo.lr=1e-5"], samples=4096)
    assert (strike.task, strike.samples, strike.env.rsi_prob, strike.ppo.lr) == ("strike", 4096, 0.5, 1e-5)
    assert strike.clip_weights["kick"] == 0.6 and strike.tracking.weight == 0.31
    on_paper = resolve_config("strike", preset="paper")  # the preset first, the recipe over it
    assert on_paper.network.preset == "paper" and on_paper.env.rsi_prob == 0.5
    with pytest.raises(PadlError, match="unknown recipe 'nope'"):
        resolve_config("nope")


def test_recipe_files_are_mappings_of_known_keys(tmp_path):
    from padl.errors import PadlError
    from padl.rl.recipe import recipe_names

    assert recipe_names() == ["facing", "location", "paper", "skill", "strike"]
    for name in recipe_names():
        resolve_config(name)  # every shipped recipe resolves
    mine = tmp_path / "mine.yaml"
    mine.write_text("task: location\ngoal: {location_near_m: 1.0}\n")
    assert resolve_config(str(mine)).goal.location_near_m == 1.0
    mine.write_text("ppo: {learning_rate: 1.0}\n")
    with pytest.raises(PadlError, match="unknown key.*learning_rate"):
        resolve_config(str(mine))
    mine.write_text("- a list\n")
    with pytest.raises(PadlError, match="a mapping"):
        resolve_config(str(mine))


def test_tracking_reward_compares_the_pose_with_the_clip_at_the_episode_phase():
    import math

    library = MotionLibrary(load_dataset())
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = TaskEnv(sim, library, _latents(), EnvConfig(rsi_prob=1.0), torch.Generator().manual_seed(5))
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
    tracking = TrackingConfig(root_vel_weight=0.4, root_vel_scale=2.0)
    with make_simulator(SimConfig(num_envs=2)) as sim:
        env = TaskEnv(sim, library, _latents(), EnvConfig(rsi_prob=1.0), torch.Generator().manual_seed(3),
                       tracking=tracking)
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


def test_tracking_stops_at_the_end_of_a_clip_that_does_not_loop():
    library = MotionLibrary(load_dataset())
    kick = library.index("kick")
    assert not library.loop[kick]
    with make_simulator(SimConfig(num_envs=1)) as sim:
        env = TaskEnv(sim, library, _latents(), EnvConfig(rsi_prob=1.0))
        env.reset()
        env.clips[0], env.ref_start[0], env.tracked[0] = kick, 0.0, True
        state = sim.get_state()
        end = int(library.duration[kick] / sim.control_dt)
        assert env.tracking_reward(state, env.clips, torch.tensor([end - 1]))[0] > 0
        assert env.tracking_reward(state, env.clips, torch.tensor([end + 2]))[0] == 0
