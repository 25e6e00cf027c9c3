import math

import numpy as np
import pytest
import torch

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.errors import PadlError
from padl.sim import BlockConfig, SceneConfig, SimConfig, make_simulator
from padl.sim.scene import build_scene_model, ring_layout


def _standing(n, height=0.89):
    return torch.as_tensor(default_qpos(height)).expand(n, QPOS_SIZE).clone(), torch.zeros(n, QPOS_SIZE - 1, dtype=torch.float64)


def test_welded_root_holds_default_pose_for_two_seconds():
    with make_simulator(SimConfig(num_envs=2), SceneConfig(weld_root=True)) as sim:
        targets = torch.zeros(2, 31)
        worst = 0.0
        for _ in range(round(2.0 / sim.control_dt)):
            sim.step(targets)
            worst = max(worst, sim.get_state().dof_pos.abs().max().item())
        assert worst < 0.05


def test_free_character_stands_under_pd():
    with make_simulator(SimConfig(num_envs=1)) as sim:
        for _ in range(60):
            sim.step(torch.zeros(1, 31))
        st = sim.get_state()
        assert 0.8 < st.root_pos[0, 2] < 0.95
        contact = dict(zip(sim.layout.body_names, st.body_contact[0].tolist()))
        assert contact["right_foot"] and contact["left_foot"]
        assert sum(contact.values()) == 2


def test_pd_tracks_a_bent_elbow():
    with make_simulator(SimConfig(num_envs=1), SceneConfig(weld_root=True)) as sim:
        elbow = sim.layout.hinge_names.index("right_elbow")
        targets = torch.zeros(1, 31)
        targets[0, elbow] = -1.2
        for _ in range(60):
            sim.step(targets)
        assert abs(sim.get_state().dof_pos[0, elbow].item() + 1.2) < 0.05


def _run(sim, steps, seed):
    g = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(steps):
        sim.step(0.3 * torch.randn(sim.num_envs, 31, generator=g))
        st = sim.get_state()
        out.append(torch.cat((st.root_pos, st.root_quat, st.dof_pos, st.dof_vel, st.body_pos.flatten(1)), dim=1))
    return torch.stack(out)


def test_step_is_deterministic_across_instances_and_thread_counts():
    with make_simulator(SimConfig(num_envs=4, threads=1)) as a, make_simulator(SimConfig(num_envs=4, threads=2)) as b:
        ra, rb = _run(a, 40, seed=3), _run(b, 40, seed=3)
    assert torch.equal(ra, rb)
    assert ra[-1, :, 7:38].abs().max() > 0.05  # the random targets really moved the joints


def test_chunked_stepping_and_read_out_match_one_thread_bitwise():
    """Uneven chunks taken by two threads, whichever thread is free reading out the stepped
    chunks once none is left to step: every field of the state equals one thread's, bit for
    bit, with a block in the scene and environments falling onto the floor."""
    from padl.sim.mujoco_cpu import MujocoCpuSimulator

    scene = SceneConfig(blocks=[BlockConfig("red", (0.6, 0.0))])
    one = MujocoCpuSimulator(SimConfig(num_envs=7, threads=1), scene)
    chunked = MujocoCpuSimulator(SimConfig(num_envs=7, threads=2), scene, chunk_size=3)
    assert [(c.start, c.stop) for c in chunked._chunks] == [(0, 3), (3, 6), (6, 7)]
    g = torch.Generator().manual_seed(5)
    contacts = 0
    try:
        for _ in range(45):
            targets = 0.8 * torch.randn(7, 31, generator=g)
            one.step(targets)
            chunked.step(targets)
            a, b = one.get_state(), chunked.get_state()
            for field in a.__dataclass_fields__:
                assert torch.equal(getattr(a, field), getattr(b, field)), field
            contacts += int(a.body_contact.sum())
    finally:
        one.close()
        chunked.close()
    assert contacts > 0


def test_stepped_observations_staged_by_two_threads_equal_the_torch_observation_of_their_states():
    """The observation of a step (chunks staged on two threads, then finished over every
    environment at once) is `compute_character_observation` of the step's own state."""
    from padl.character.layout import default_layout
    from padl.character.observation import compute_character_observation, compute_key_points, observation_indices
    from padl.sim.mujoco_cpu import MujocoCpuSimulator

    idx = observation_indices(default_layout())
    g = torch.Generator().manual_seed(3)
    lowest = math.inf
    with MujocoCpuSimulator(SimConfig(num_envs=7, threads=2), chunk_size=3) as sim:
        for _ in range(20):
            sim.step(0.8 * torch.randn(7, 31, generator=g))
            s = sim.get_state()
            key = compute_key_points(s.body_pos.double(), s.body_quat.double(), idx.key_bodies,
                                     idx.key_offsets.double())
            ref = compute_character_observation(
                s.root_pos.double(), s.root_quat.double(), s.root_lin_vel.double(), s.root_ang_vel.double(),
                s.dof_pos.double(), s.dof_vel.double(), key, idx)
            assert torch.allclose(s.character_obs.double(), ref, atol=1e-4, rtol=1e-5)
            lowest = min(lowest, float(s.root_pos[:, 2].min()))
    assert lowest < 0.6  # they fall: turned and tilted poses, not only standing ones


def test_a_cached_reset_read_out_equals_a_fresh_one(rng):
    """Resetting to a state reset to before takes its read-out from the cache: bitwise what a
    fresh simulator computes for it."""
    from tests.conftest import random_character_qpos

    scene = SceneConfig(blocks=[BlockConfig("red", (0.6, 0.0))])
    qpos = torch.as_tensor(random_character_qpos(rng, 2, build_scene_model(scene)))
    qpos[:, 2] = 0.2  # limbs on the floor: contact flags in the read-out
    qvel = torch.as_tensor(rng.normal(size=(2, QPOS_SIZE - 1)))
    with make_simulator(SimConfig(num_envs=3), scene) as a, make_simulator(SimConfig(num_envs=3), scene) as b:
        a.reset(torch.tensor([0]), qpos[:1], qvel[:1])
        cached = len(a._reset_cache)
        a.reset(torch.tensor([2, 1]), qpos, qvel)  # env 2: the state env 0 had (a hit), env 1: a new one
        assert len(a._reset_cache) == cached + 1
        b.reset(torch.tensor([2, 1]), qpos, qvel)
        sa, sb = a.get_state(), b.get_state()
        for field in sa.__dataclass_fields__:
            assert torch.equal(getattr(sa, field)[1:], getattr(sb, field)[1:]), field
            assert torch.equal(getattr(sa, field)[2], getattr(sa, field)[0]), field
        assert sa.body_contact[2].any()


def test_reset_restarts_an_environment_exactly():
    with make_simulator(SimConfig(num_envs=3)) as sim:
        first = _run(sim, 20, seed=5)
        qpos, qvel = _standing(3)
        sim.reset(torch.arange(3), qpos, qvel)
        again = _run(sim, 20, seed=5)
    assert torch.equal(first, again)


def test_reset_sets_requested_state():
    with make_simulator(SimConfig(num_envs=2)) as sim:
        qpos, qvel = _standing(1, height=1.2)
        qpos[0, 0:2] = torch.tensor([3.0, -2.0])
        qpos[0, 3:7] = torch.tensor([math.cos(0.5), 0, 0, math.sin(0.5)], dtype=torch.float64)
        qvel[0, 0] = 1.5
        sim.reset(torch.tensor([1]), qpos, qvel)
        st = sim.get_state()
        assert torch.allclose(st.root_pos[1], torch.tensor([3.0, -2.0, 1.2]))
        assert torch.allclose(st.root_lin_vel[1], torch.tensor([1.5, 0, 0]))
        assert torch.allclose(st.body_pos[1, 0], st.root_pos[1])
        assert torch.allclose(st.root_pos[0], torch.tensor([0.0, 0.0, 0.89]))
        assert torch.allclose(st.character_qpos()[1].double(), qpos[0], atol=1e-6)


def test_contact_flags_for_a_lying_character():
    import mujoco

    with make_simulator(SimConfig(num_envs=1)) as sim:
        qpos, qvel = _standing(1, height=0.15)
        # lying on the back (pitch -90 degrees about y), dropped a few cm, left to settle
        qpos[0, 3:7] = torch.tensor([math.cos(-math.pi / 4), 0, math.sin(-math.pi / 4), 0], dtype=torch.float64)
        sim.reset(torch.tensor([0]), qpos, qvel)
        for _ in range(30):
            sim.step(torch.zeros(1, 31))
        flags = dict(zip(sim.layout.body_names, sim.get_state().body_contact[0].tolist()))
        # the same bodies, found independently from MuJoCo's contact list at the final state
        m = sim.model
        d = mujoco.MjData(m)
        d.qpos[:] = sim.full_qpos(0)
        mujoco.mj_forward(m, d)
        floor = m.geom("floor").id
        touching = set()
        for c in d.contact[: d.ncon]:
            if floor in (c.geom1, c.geom2):
                other = c.geom2 if c.geom1 == floor else c.geom1
                touching.add(m.body(m.geom_bodyid[other]).name)
    assert {b for b, on in flags.items() if on} == touching
    assert touching - {"right_foot", "left_foot"}  # something other than the feet is down
    assert flags["shield"]


def _floor_bodies(m, qpos: np.ndarray) -> set[str]:
    """Character bodies touching the floor at full qpos `qpos`, from MuJoCo's own contact list."""
    import mujoco

    from padl.character.layout import BODY_NAMES

    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    floor = m.geom("floor").id
    return {m.body(m.geom_bodyid[c.geom2 if c.geom1 == floor else c.geom1]).name
            for c in d.contact[: d.ncon] if floor in (c.geom1, c.geom2)} & set(BODY_NAMES)


def test_contact_flags_right_after_resets_and_restores(rng):
    """Reset states (more than one batch of the reset kinematics model), some lying, some
    standing, one leaning on a block: the flags are the bodies on the floor, as MuJoCo's
    contact list of the scene says (block contacts do not count)."""
    from tests.conftest import random_character_qpos

    n = 11
    with make_simulator(SimConfig(num_envs=n), SceneConfig(blocks=[BlockConfig("red", (0.5, 0.0))])) as sim:
        qpos, qvel = _standing(n)
        qpos[1:9] = torch.as_tensor(random_character_qpos(rng, 8, sim.model))
        qpos[1:9, 2] = torch.as_tensor(rng.uniform(0.05, 0.4, size=8))  # low: limbs through the floor
        qpos[9, :2] = torch.tensor([0.3, 0.0])  # standing, its front against the block
        sim.reset(torch.arange(n), qpos, qvel)
        saved = sim.save_physics_state()

        def check() -> int:
            flags = sim.get_state().body_contact
            down = 0
            for i in range(n):
                touching = _floor_bodies(sim.model, sim.full_qpos(i))
                assert {b for b, on in zip(sim.layout.body_names, flags[i].tolist()) if on} == touching, i
                down += bool(touching - {"right_foot", "left_foot"})
            return down

        assert check() >= 4  # the test means something: several lie on the floor
        for _ in range(3):
            sim.step(torch.zeros(n, 31))
        sim.restore_physics_state(saved)
        check()


def test_world_angular_velocity():
    with make_simulator(SimConfig(num_envs=1)) as sim:
        qpos, qvel = _standing(1, height=2.0)
        # yawed by 90 degrees, spinning about the world z axis
        qpos[0, 3:7] = torch.tensor([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)], dtype=torch.float64)
        qvel[0, 5] = 2.0  # body-frame z = world z here
        qvel[0, 3] = 1.0  # body x = world y after the yaw
        sim.reset(torch.tensor([0]), qpos, qvel)
        w = sim.get_state().root_ang_vel[0]
        assert torch.allclose(w, torch.tensor([0.0, 1.0, 2.0]), atol=1e-6)


def test_blocks_are_in_the_state_and_can_be_toppled():
    blocks = [BlockConfig("red", (1.5, 0.0)), BlockConfig("blue", (-2.0, 1.0))]
    with make_simulator(SimConfig(num_envs=2), SceneConfig(blocks=blocks)) as sim:
        assert sim.object_names == ("red", "blue")
        st = sim.get_state()
        assert st.object_pos.shape == (2, 2, 3)
        assert torch.allclose(st.object_pos[0, 0], torch.tensor([1.5, 0.0, 0.5]))
        assert torch.allclose(st.object_quat[0, 1], torch.tensor([1.0, 0, 0, 0]))
        # push the red block in env 1 at its top: it should tip over within two seconds
        oq = torch.zeros(1, 2, 7, dtype=torch.float64)
        oq[0, :, 3] = 1
        oq[0, 0, :3] = torch.tensor([1.5, 0.0, 0.5])
        oq[0, 1, :3] = torch.tensor([-2.0, 1.0, 0.5])
        ov = torch.zeros(1, 2, 6, dtype=torch.float64)
        # tipping about its leading bottom edge at 4 rad/s: v = w x (com - edge)
        ov[0, 0, :3] = torch.tensor([2.0, 0.0, 0.8])
        ov[0, 0, 4] = 4.0
        qpos, qvel = _standing(1)
        sim.reset(torch.tensor([1]), qpos, qvel, oq, ov)
        for _ in range(60):
            sim.step(torch.zeros(2, 31))
        st = sim.get_state()
        from padl.character.rotations import quat_rotate

        up = quat_rotate(st.object_quat[:, 0], torch.tensor([0.0, 0, 1]).expand(2, 3))
        assert up[0, 2] > 0.99  # untouched block stays upright
        assert up[1, 2] < 0.3  # pushed block toppled


def test_block_angular_velocity_is_in_the_world_frame():
    import mujoco

    blocks = [BlockConfig("red", (1.5, 0.0)), BlockConfig("blue", (-2.0, 1.0))]
    with make_simulator(SimConfig(num_envs=2), SceneConfig(blocks=blocks)) as sim:
        oq = torch.zeros(2, 2, 7, dtype=torch.float64)
        oq[:, 0, :3] = torch.tensor([1.5, 0.0, 3.0])  # in the air: nothing touches it during the step
        oq[:, 1, :3] = torch.tensor([-2.0, 1.0, 0.5])
        oq[:, :, 3] = 1.0
        # red: rolled 90 degrees about world x, so its body z axis is world -y
        oq[:, 0, 3:7] = torch.tensor([math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0], dtype=torch.float64)
        ov = torch.zeros(2, 2, 6, dtype=torch.float64)
        ov[:, 0, 5] = 3.0  # MuJoCo's free joint: body-frame angular velocity, about body z
        qpos, qvel = _standing(2)
        sim.reset(torch.arange(2), qpos, qvel, oq, ov)
        assert torch.allclose(sim.get_state().object_ang_vel[:, 0], torch.tensor([0.0, -3.0, 0.0]), atol=1e-5)
        assert torch.allclose(sim.get_state().object_ang_vel[:, 1], torch.zeros(3))
        sim.step(torch.zeros(2, 31))
        st = sim.get_state()
        m, d = sim.model, mujoco.MjData(sim.model)
        d.qpos[:] = sim.full_qpos(0)
        d.qvel[:] = sim.save_physics_state()[0, sim._qvel_at : sim._qvel_at + m.nv]
        mujoco.mj_forward(m, d)
        res = np.zeros(6)  # MuJoCo's world-frame (angular, linear) velocity of the red block
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, m.body("block_red").id, res, 0)
        assert np.allclose(st.object_ang_vel[0, 0].numpy(), res[:3], atol=1e-4)
        assert abs(float(st.object_ang_vel[0, 0].norm()) - 3.0) < 0.05  # free flight keeps the spin


def test_scene_rejects_bad_blocks():
    with pytest.raises(PadlError, match="unknown block colour"):
        build_scene_model(SceneConfig(blocks=[BlockConfig("chartreuse")]))
    with pytest.raises(PadlError, match="share the colour"):
        build_scene_model(SceneConfig(blocks=[BlockConfig("red"), BlockConfig("red", (5, 5))]))
    assert len(ring_layout(["red", "green", "blue"])) == 3


def test_inputs_are_validated():
    with make_simulator(SimConfig(num_envs=2)) as sim:
        with pytest.raises(PadlError, match="pd_targets must have shape"):
            sim.step(torch.zeros(3, 31))
        with pytest.raises(PadlError, match="NaN"):
            sim.step(torch.full((2, 31), float("nan")))
        qpos, qvel = _standing(1)
        with pytest.raises(PadlError, match="env ids"):
            sim.reset(torch.tensor([2]), qpos, qvel)
        with pytest.raises(PadlError, match="qvel must have shape"):
            sim.reset(torch.tensor([0]), qpos, qvel[:, :10])


@pytest.mark.parametrize("fields, message", [({"precision": "half"}, "sim.precision must be"),
                                             ({"naconmax": -1}, "must be >= 0"), ({"njmax": -2}, "must be >= 0")])
def test_physics_settings_are_checked_by_the_simulator_and_a_runs_sim_section(fields, message):
    from padl.config import config_from_dict
    from padl.rl.config import TrainConfig

    with pytest.raises(PadlError, match=message):
        make_simulator(SimConfig(num_envs=1, **fields))
    with pytest.raises(PadlError, match=message):
        config_from_dict(TrainConfig, {"sim": fields})


def test_unknown_backend():
    with pytest.raises(PadlError, match="unknown simulator backend"):
        make_simulator(SimConfig(backend="bullet"))


def test_save_and_restore_physics_state():
    with make_simulator(SimConfig(num_envs=2)) as sim:
        _run(sim, 5, seed=1)
        saved = sim.save_physics_state()
        a = _run(sim, 10, seed=2)
        sim.restore_physics_state(saved)
        b = _run(sim, 10, seed=2)
    assert torch.equal(a, b)
    assert isinstance(saved, np.ndarray)


def test_physics_restart_after_an_instability_is_reported():
    # a hinge rate beyond MuJoCo's limit makes it restart that environment from the model default
    with make_simulator(SimConfig(num_envs=3)) as sim:
        qpos, qvel = _standing(3)
        qvel[1, 6 + 10] = 1e11
        sim.reset(torch.arange(3), qpos, qvel)
        sim.step(torch.zeros(3, 31))
        st = sim.get_state()
        assert st.unstable.tolist() == [False, True, False]
        assert torch.isfinite(st.dof_vel).all()
        sim.step(torch.zeros(3, 31))  # the restarted environment steps on normally
        assert not sim.get_state().unstable.any()


def test_abdomen_servo_stays_stable_under_random_targets():
    # regression: with armature 0.02 on the abdomen, random actions hit MuJoCo's bad-QACC restart
    # about once per ~120 control steps (16 characters x 600 steps -> ~80 restarts)
    from padl.env.actions import action_to_pd_targets, make_action_mapping

    with make_simulator(SimConfig(num_envs=16)) as sim:
        amap = make_action_mapping(sim.layout)
        gen = torch.Generator().manual_seed(0)
        restarts = 0
        for _ in range(600):
            sim.step(action_to_pd_targets(0.5 * torch.randn(16, amap.size, generator=gen), amap))
            restarts += int(sim.get_state().unstable.sum())
        assert restarts <= 1


def test_sword_and_shield_hit_floor_and_blocks_but_not_their_own_body():
    import mujoco

    m = build_scene_model(SceneConfig(blocks=[BlockConfig("red", (0.5, 0.0))]))
    d = mujoco.MjData(m)
    # a pose (sunk into the floor) that drives the blade down through the right thigh and the floor
    d.qpos[:] = m.qpos0
    d.qpos[:38] = default_qpos(0.7)
    names = [m.joint(j).name for j in range(m.njnt)]
    d.qpos[m.jnt_qposadr[names.index("right_hand_y")]] = 1.4
    d.qpos[m.jnt_qposadr[names.index("right_hand_z")]] = 0.5
    mujoco.mj_fwdPosition(m, d)
    fromto = np.zeros(6)
    assert mujoco.mj_geomDistance(m, d, m.geom("sword_blade").id, m.geom("right_thigh").id, 1.0, fromto) < -0.03
    bodies = lambda c: {m.body(m.geom_bodyid[c.geom1]).name, m.body(m.geom_bodyid[c.geom2]).name}  # noqa: E731
    pairs = [bodies(c) for c in d.contact[: d.ncon]]
    assert not any("sword" in p and p & {"right_thigh", "right_shin", "right_foot", "pelvis"} for p in pairs)
    assert any(p == {"sword", "world"} for p in pairs)  # ... while its tip is in the floor
    # the filter itself: props pass through the body, not through the floor or blocks
    def collide(a, b):
        ga, gb = m.geom(a), m.geom(b)
        return bool((ga.contype & gb.conaffinity) | (gb.contype & ga.conaffinity))

    for prop in ("sword_blade", "shield"):
        assert collide(prop, "floor") and collide(prop, "block_red")
        assert not collide(prop, "right_thigh") and not collide(prop, "torso")
    assert collide("right_hand", "right_thigh") and collide("pelvis", "floor")


def test_reset_with_repeated_ids_keeps_the_last_row_and_its_read_out():
    """More reset rows than environments (an id repeated): like numpy's fancy assignment,
    the last row for an id wins, in the state and in what get_state reports."""
    with make_simulator(SimConfig(num_envs=2)) as sim:
        qpos, qvel = _standing(3)
        qpos[:, 0] = torch.tensor([0.5, 1.0, 2.0], dtype=torch.float64)
        sim.reset(torch.tensor([0, 1, 1]), qpos, qvel)
        st = sim.get_state()
        assert torch.allclose(st.root_pos[:, 0], torch.tensor([0.5, 2.0]))
        assert torch.allclose(st.body_pos[:, 0, 0], torch.tensor([0.5, 2.0]))
        assert sim.full_qpos(1)[0] == 2.0
