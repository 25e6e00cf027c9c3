import math
from dataclasses import replace

import pytest
import torch

from padl.checkpoint import read_checkpoint
from padl.embedding.space import default_checkpoint_dir
from padl.env.tasks.tasks import FacingTask, LocationTask, StrikeTask, make_task
from padl.errors import PadlError
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.config import TrainConfig, make_run_env

LIB = None


def _env(task, n=4, seed=0):
    global LIB
    LIB = LIB or MotionLibrary(load_dataset())
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    return make_run_env(TrainConfig(task=task, num_envs=n), LIB, latents, seed=seed)


@pytest.mark.parametrize("task, goal_dim", [("skill", 0), ("facing", 2), ("location", 2), ("strike", 15)])
def test_every_task_steps(task, goal_dim):
    sim, env = _env(task)
    with sim:
        obs = env.reset()
        assert obs.shape == (4, 140 + goal_dim + 128)
        for _ in range(5):
            step = env.step(torch.zeros(4, env.action_size))
            assert step.obs.shape == step.pre_reset_obs.shape == obs.shape
            assert torch.isfinite(step.task_reward).all() and step.success.dtype == torch.bool
        if task == "skill":
            assert (step.task_reward == 0).all()


def test_block_targets_are_placed_around_the_character():
    sim, env = _env("strike", n=8, seed=3)
    with sim:
        env.reset()
        st = sim.get_state()
        d = (st.object_pos[:, 0, :2] - st.root_pos[:, :2]).norm(dim=-1)
        assert (d >= 2.0 - 1e-3).all() and (d <= 8.0 + 1e-3).all()
        assert torch.allclose(st.object_pos[:, 0, 2], torch.full((8,), 0.5))
        goal = env.task.goal_features(st)
        # the goal's first three numbers are the block relative to the pelvis, heading frame
        assert torch.allclose(goal[:, :3].norm(dim=-1), (st.object_pos[:, 0] - st.root_pos).norm(dim=-1), atol=1e-5)


def test_facing_goal_is_in_the_heading_frame():
    from padl.sim.base import SimState

    task = FacingTask(2)
    task.target = torch.tensor([[0.0, 1.0], [1.0, 0.0]])
    quat = torch.tensor([[math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]] * 2)  # facing +y
    z = torch.zeros(2, 3)
    st = SimState(z, quat, z, z, torch.zeros(2, 31), torch.zeros(2, 31), torch.zeros(2, 17, 3), torch.zeros(2, 17, 4),
                  torch.zeros(2, 17, dtype=torch.bool), *(torch.zeros(2, 0, k) for k in (3, 4, 3, 3)))
    g = task.goal_features(st)
    assert torch.allclose(g, torch.tensor([[1.0, 0.0], [0.0, -1.0]]), atol=1e-6)
    assert torch.allclose(task.reward(st), torch.tensor([0.5, 0.0]), atol=1e-6)
    assert task.success(st).tolist() == [True, False]


def test_unknown_task():
    with pytest.raises(PadlError, match="unknown task"):
        make_task("dance", 2)
    assert LocationTask.reward_target == 0.15 and StrikeTask.reward_target == 0.3


def test_observation_follows_a_goal_changed_by_hand():
    sim, env = _env("facing", n=2)
    with sim:
        obs = env.reset()
        assert torch.equal(env.observation(), obs)  # nothing changed: the reset's observation
        env.task.target[:] = torch.tensor([[0.0, 1.0], [0.0, -1.0]])
        new = env.observation()
        goal = slice(env.char_obs_size, env.char_obs_size + 2)
        assert torch.equal(new[:, :env.char_obs_size], obs[:, :env.char_obs_size])  # same character
        assert torch.equal(new[:, goal], env.task.goal_features(sim.get_state()))
        assert not torch.allclose(new[:, goal], obs[:, goal])
        # the next step's pre-reset observation carries the same goal rule
        step = env.step(torch.zeros(2, env.action_size))
        assert torch.equal(step.pre_reset_obs[:, goal], env.task.goal_features(step.state))


def test_block_angle_limit_widens_linearly_to_any_direction():
    from padl.env.tasks.tasks import block_angle_limit_deg

    assert block_angle_limit_deg(180.0, 0, 10**9) == 180.0  # the paper: any direction
    assert block_angle_limit_deg(30.0, 0, 10**9) == 30.0  # no curriculum: fixed
    assert block_angle_limit_deg(30.0, 1000, 0) == 30.0
    assert block_angle_limit_deg(30.0, 1000, 400) == pytest.approx(30.0 + 150.0 * 0.4)
    assert block_angle_limit_deg(30.0, 1000, 5000) == 180.0


def _bearings_deg(task, heading, n):
    """Directions (degrees, about `heading`) of the blocks task.reset places around the origin."""
    qpos, _ = task.reset(torch.arange(n), torch.zeros(n, 2, dtype=torch.float64), torch.full((n,), heading))
    a = torch.atan2(qpos[:, 0, 1], qpos[:, 0, 0]) - heading
    return torch.rad2deg(torch.atan2(torch.sin(a), torch.cos(a)))


def test_blocks_lie_within_the_angle_limit_about_the_heading():
    from padl.env.tasks.tasks import TaskConfig

    n, heading = 2000, 2.5  # radians: the half-widths are about the character's heading, not world +x
    narrow = LocationTask(n, TaskConfig(block_angle_deg=20.0), torch.Generator().manual_seed(0))
    b = _bearings_deg(narrow, heading, n)
    assert b.abs().max() <= 20.0 + 1e-3 and b.abs().max() > 19.0 and (b > 0).any() and (b < 0).any()
    paper = LocationTask(n, TaskConfig(), torch.Generator().manual_seed(0))
    assert _bearings_deg(paper, heading, n).abs().max() > 170.0  # any direction
    # the curriculum widens with the trainer's sample count
    curr = StrikeTask(n, TaskConfig(block_angle_deg=20.0, block_angle_curriculum_samples=1000),
                      torch.Generator().manual_seed(0))
    curr.training_samples = 500
    assert curr.angle_limit_deg() == pytest.approx(100.0)
    b = _bearings_deg(curr, heading, n)
    assert b.abs().max() <= 100.0 + 1e-3 and b.abs().max() > 95.0


def test_the_trainer_drives_the_block_curriculum():
    from padl.env.tasks.tasks import TaskConfig
    from padl.rl.trainer import Trainer

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    global LIB
    LIB = LIB or MotionLibrary(load_dataset())
    cfg = TrainConfig(task="location", num_envs=4, goal=TaskConfig(block_angle_deg=0.0,
                                                                    block_angle_curriculum_samples=256))
    cfg.ppo.horizon = 32
    sim, env = make_run_env(cfg, LIB, latents)
    with sim:
        trainer = Trainer(env, cfg)
        assert env.task.angle_limit_deg() == 0.0
        # the first episodes' blocks (limit 0) lie straight ahead of each character, whatever its
        # (reference-state) heading
        goal = env.task.goal_features(sim.get_state())
        assert (goal[:, 0] > 1.9).all() and torch.allclose(goal[:, 1], torch.zeros(4), atol=1e-3)
        trainer.rollout()  # 128 samples
        trainer.rollout()  # its start saw 128 of the 256
        assert env.task.angle_limit_deg() == pytest.approx(90.0)


def _standing_state(xy, yaw):
    """A SimState of N pelvises at xy (N,2) with headings yaw (N,) radians."""
    from padl.sim.base import SimState

    n = len(yaw)
    quat = torch.stack((torch.cos(yaw / 2), torch.zeros(n), torch.zeros(n), torch.sin(yaw / 2)), dim=-1)
    pos = torch.cat((xy, torch.ones(n, 1)), dim=-1)
    z = torch.zeros(n, 3)
    return SimState(pos, quat, z, z, torch.zeros(n, 31), torch.zeros(n, 31), torch.zeros(n, 17, 3),
                    torch.zeros(n, 17, 4), torch.zeros(n, 17, dtype=torch.bool), *(torch.zeros(n, 0, k) for k in (3, 4, 3, 3)))


def test_facing_point_targets_are_re_aimed_as_the_character_moves():
    from padl.env.tasks.tasks import TaskConfig

    task = FacingTask(64, TaskConfig(facing_point_prob=0.5), torch.Generator().manual_seed(1))
    start = torch.tensor([[1.0, -2.0]]).repeat(64, 1)
    task.reset(torch.arange(64), start.double(), torch.zeros(64))
    assert 16 < int(task.is_point.sum()) < 48  # about half the episodes have a point
    dist = (task.point - start).norm(dim=-1)
    assert ((dist >= 2.0 - 1e-5) & (dist <= 8.0 + 1e-5)).all()
    fixed = task.target.clone()
    # at the start d* points at the point: d* = (point - start) / |point - start| for every episode
    assert torch.allclose(fixed, (task.point - start) / dist[:, None], atol=1e-5)
    # the character walks to 1 m short of each point, facing +x: point episodes' d* turns, the rest stay
    moved = task.point - fixed * 1.0 + torch.tensor([0.0, 0.5])  # beside the line, half a metre off
    st = _standing_state(moved, torch.zeros(64))
    g = task.goal_features(st)
    want = torch.nn.functional.normalize(task.point - moved, dim=-1)
    assert torch.allclose(task.target[task.is_point], want[task.is_point], atol=1e-5)
    assert torch.equal(task.target[~task.is_point], fixed[~task.is_point])
    assert torch.allclose(g, task.target, atol=1e-5)  # heading 0: the heading frame is the world
    assert torch.allclose(task.reward(st), task.target[:, 0].clamp(max=0.5), atol=1e-6)  # facing +x: d . d* = x


def test_facing_without_points_draws_what_it_always_drew():
    from padl.env.tasks.tasks import TaskConfig

    a, b = (FacingTask(8, TaskConfig(facing_point_prob=p), torch.Generator().manual_seed(4)) for p in (0.0, 1.0))
    for task in (a, b):
        task.reset(torch.arange(8), torch.zeros(8, 2, dtype=torch.float64), torch.zeros(8))
    assert torch.equal(a.target, b.target) and not a.is_point.any() and b.is_point.all()
    with pytest.raises(PadlError, match="facing_point_prob"):
        TaskConfig(facing_point_prob=1.5)


def test_the_facing_stillness_weight_pays_for_turning_on_the_spot():
    from padl.env.tasks.tasks import TaskConfig

    plain, still = FacingTask(3), FacingTask(3, TaskConfig(facing_still_weight=0.5))
    for task in (plain, still):
        task.target = torch.tensor([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    st = _standing_state(torch.zeros(3, 2), torch.zeros(3))
    speed = torch.tensor([0.0, 1.2, 3.0])  # standing, a walk, a run, each along +x
    moving = replace(st, root_lin_vel=torch.stack((speed, torch.zeros(3), torch.zeros(3)), dim=-1))
    assert torch.equal(plain.reward(moving), plain.reward(st))  # the paper's reward reads no speed
    extra = still.reward(moving) - plain.reward(moving)
    assert torch.allclose(extra, 0.5 * torch.exp(-speed**2), atol=1e-6)
    assert extra[0] == 0.5 and extra[1] < 0.15 and extra[2] < 1e-3  # standing pays most
    with pytest.raises(PadlError, match="facing_still_weight"):
        TaskConfig(facing_still_weight=-0.1)


def test_block_bearing_is_the_angle_between_facing_and_the_direction_to_the_block():
    yaw = torch.tensor([0.0, 0.0, 0.0, math.pi / 2])
    state = _standing_state(torch.zeros(4, 2), yaw)
    blocks = torch.tensor([[1.0, 1.0, 0.5], [0.0, 2.0, 0.5], [-3.0, 0.0, 0.5], [0.0, -1.0, 0.5]])
    state = replace(state, object_pos=blocks[:, None])
    task = StrikeTask(4)
    torch.testing.assert_close(task.bearing_deg(state), torch.tensor([45.0, 90.0, 180.0, 180.0]))


@pytest.mark.parametrize("task", ["facing", "location", "strike"])
def test_a_steps_task_reward_is_the_reward_function_of_the_state_it_reached(task):
    from padl.character.rotations import heading_angle
    from padl.env.tasks.rewards import compute_facing_reward, compute_location_reward, compute_strike_reward

    goal = replace(TrainConfig().goal, face_block_weight=0.4, location_near_m=1.5,
                   facing_reward_cap=0.7, min_distance=1.0, max_distance=3.0)
    lib = MotionLibrary(load_dataset())
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    sim, env = make_run_env(TrainConfig(task=task, num_envs=6, goal=goal), lib, latents, seed=2)
    g = torch.Generator().manual_seed(5)
    checked = 0
    with sim:
        env.reset()
        for _ in range(12):
            target = env.task.target.clone() if task == "facing" else None
            step = env.step(0.3 * torch.randn(6, env.action_size, generator=g))
            st = step.state  # the state the step reached, before any reset
            h = heading_angle(st.root_quat)
            facing = torch.stack((torch.cos(h), torch.sin(h)), dim=-1)
            root, vel = st.root_pos[:, :2], st.root_lin_vel[:, :2]
            if task == "facing":
                expected = compute_facing_reward(facing, target, 0.7)
            else:
                block = st.object_pos[:, 0, :2]
                to_block = (block - root) / (block - root).norm(dim=-1, keepdim=True)
                bonus = 0.4 * (facing * to_block).sum(-1)
                expected = bonus + (compute_location_reward(root, vel, block, 1.5) if task == "location"
                                    else compute_strike_reward(root, vel, block, st.object_quat[:, 0]))
            assert torch.allclose(step.task_reward, expected.to(step.task_reward.dtype), atol=1e-5)
            checked += 6
    assert checked == 72


def test_the_targets_bearing_is_signed_to_the_left_and_sorted_into_sides():
    from padl.env.tasks.tasks import bearing_side, signed_bearing_deg

    facing = torch.tensor([[1.0, 0.0]] * 5 + [[0.0, 1.0]])
    targets = torch.tensor([[1.0, 0.1], [0.0, 2.0], [0.0, -1.0], [-1.0, 0.01], [-1.0, -0.01], [1.0, 0.0]])
    bearings = signed_bearing_deg(facing, targets)
    expected = [math.degrees(math.atan2(0.1, 1.0)), 90.0, -90.0, 179.43, -179.43, -90.0]
    assert bearings.tolist() == pytest.approx(expected, abs=0.01)
    assert [bearing_side(b) for b in bearings.tolist()] == ["ahead", "left", "right", "behind", "behind", "right"]
    assert [bearing_side(b) for b in (29.9, 30.0, 150.0, 150.1, -30.0, -150.0)] == [
        "ahead", "left", "left", "behind", "right", "right"]
