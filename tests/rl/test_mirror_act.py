"""Acting through the mirror: each task's goal reflects by its signs, the rule picks the rows
whose target lies past the threshold on its side, and a policy acting through the mirror does
what it would do in the mirror image of the scene, reflected back."""

import math

import pytest
import torch

from padl.character.mirror import (
    mirror_hinges,
    mirror_pseudovectors,
    mirror_qpos,
    mirror_quats,
    mirror_qvel,
    mirror_vectors,
)
from padl.character.observation import observe_state
from padl.env.tasks.tasks import TASKS, make_task
from padl.errors import PadlError
from padl.rl.mirror_act import MirrorConfig, goal_bearing_deg, mirror_goal, mirror_mask
from padl.sim import BlockConfig, SceneConfig, SimConfig, make_simulator

N = 16


def _character_states(seed: int = 0):
    from padl.motion.dataset import load_dataset
    from padl.motion.library import MotionLibrary

    library = MotionLibrary(load_dataset())
    gen = torch.Generator().manual_seed(seed)
    _, _, ref = library.reference_state_init(N, gen, library.sample_clips(N, gen))
    return ref.qpos, ref.qvel


def _blocks(seed: int = 0):
    """Blocks around the characters, tilted and moving."""
    gen = torch.Generator().manual_seed(seed)
    a = torch.linspace(-math.pi, math.pi, N + 1, dtype=torch.float64)[:N]
    qpos = torch.zeros(N, 1, 7, dtype=torch.float64)
    qpos[:, 0, 0], qpos[:, 0, 1], qpos[:, 0, 2] = 3 * torch.cos(a), 3 * torch.sin(a), 0.6
    quat = torch.randn(N, 4, generator=gen, dtype=torch.float64)
    qpos[:, 0, 3:] = quat / quat.norm(dim=-1, keepdim=True)
    return qpos, torch.randn(N, 1, 6, generator=gen, dtype=torch.float64)


def _mirror_blocks(qpos, qvel):
    return (torch.cat((mirror_vectors(qpos[..., :3]), mirror_quats(qpos[..., 3:])), dim=-1),
            torch.cat((mirror_vectors(qvel[..., :3]), mirror_pseudovectors(qvel[..., 3:])), dim=-1))


@pytest.mark.parametrize("name", ["location", "strike", "facing"])
def test_each_task_goal_mirrors_by_its_signs(name):
    task = make_task(name, N)
    qpos, qvel = _character_states()
    bq, bv = _blocks()
    with make_simulator(SimConfig(num_envs=N, threads=1), SceneConfig(blocks=[BlockConfig("red", (3.0, 0.0))])) as sim:
        if name == "facing":
            task.reset(torch.arange(N), qpos[:, :2])
        sim.reset(torch.arange(N), qpos, qvel, bq, bv)
        goal = task.goal_features(sim.get_state())
        sim.reset(torch.arange(N), mirror_qpos(qpos), mirror_qvel(qvel), *_mirror_blocks(bq, bv))
        if name == "facing":
            task.target = mirror_vectors(torch.cat((task.target, torch.zeros(N, 1)), dim=-1))[:, :2]
        mirrored = task.goal_features(sim.get_state())
    assert len(TASKS[name].goal_mirror_signs) == TASKS[name].goal_dim
    assert (mirror_goal(goal, TASKS[name]) - mirrored).abs().max() < 1e-4
    assert not torch.allclose(goal, mirrored, atol=1e-3)


def test_the_rule_mirrors_the_rows_past_the_threshold_on_its_side_and_keeps_them_until_past_the_other():
    bearing = torch.tensor([-170.0, -90.0, -31.0, -10.0, 0.0, 29.0, 31.0, 90.0, 179.0])
    left = mirror_mask(bearing, MirrorConfig("left", 30.0))
    right = mirror_mask(bearing, MirrorConfig("right", 30.0))
    assert left.tolist() == [False] * 6 + [True] * 3
    assert right.tolist() == [True] * 3 + [False] * 6
    assert not mirror_mask(bearing, MirrorConfig()).any()
    # rows that acted through the mirror stay in it until their target is 30 degrees to the right
    kept = mirror_mask(bearing, MirrorConfig("left", 30.0), torch.ones(9, dtype=torch.bool))
    assert kept.tolist() == [False] * 3 + [True] * 6
    assert not mirror_mask(bearing, MirrorConfig(), torch.ones(9, dtype=torch.bool)).any()
    goal = torch.tensor([[1.0, 1.0], [0.0, -2.0]])
    assert torch.allclose(goal_bearing_deg(goal, TASKS["location"]), torch.tensor([45.0, -90.0]))
    assert goal_bearing_deg(torch.zeros(2, 0), TASKS["skill"]) is None


@pytest.mark.parametrize("bad", [{"side": "both"}, {"above_deg": -1.0}, {"above_deg": 180.0}])
def test_bad_mirror_settings_are_refused(bad):
    with pytest.raises(PadlError, match="mirror"):
        MirrorConfig(**bad)


def test_a_policy_acting_through_the_mirror_does_the_mirror_image_of_what_it_does_in_the_mirrored_scene():
    from padl.embedding.space import load_clip_latents
    from padl.env.task_env import TaskEnv
    from padl.motion.dataset import load_dataset
    from padl.motion.library import MotionLibrary
    from padl.rl.policy import load_policy

    loaded = load_policy("padl/data/checkpoints/policies/location")
    loaded.cfg.mirror = MirrorConfig("left", 30.0)
    library = MotionLibrary(load_dataset())
    latents = load_clip_latents(None, library.clip_ids)
    qpos, qvel = _character_states(1)
    bq, bv = _blocks(1)
    scene = SceneConfig(blocks=[BlockConfig("red", (3.0, 0.0))])
    with make_simulator(SimConfig(num_envs=N, threads=1), scene) as sim:
        env = TaskEnv(sim, library, latents, task=make_task("location", N))
        sim.reset(torch.arange(N), qpos, qvel, bq, bv)
        state = sim.get_state()
        obs = env._policy_obs(observe_state(state, env.obs_indices), state)
        actions = loaded.act_on(obs, state)
        mirrored_rows = loaded._mirror.last_mirrored
        sim.reset(torch.arange(N), mirror_qpos(qpos), mirror_qvel(qvel), *_mirror_blocks(bq, bv))
        mstate = sim.get_state()
        mobs = env._policy_obs(observe_state(mstate, env.obs_indices), mstate)
    assert 3 <= int(mirrored_rows.sum()) <= N - 3  # targets on both sides of the threshold
    as_itself = loaded.act(obs)
    in_mirror = mirror_hinges(loaded.act(mobs))
    assert torch.allclose(actions[~mirrored_rows], as_itself[~mirrored_rows])
    assert (actions[mirrored_rows] - in_mirror[mirrored_rows]).abs().max() < 1e-3
    assert not torch.allclose(actions[mirrored_rows], as_itself[mirrored_rows], atol=1e-2)
