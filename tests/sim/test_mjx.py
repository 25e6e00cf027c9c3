"""The mjx backend (MJX's JAX implementation on JAX's CPU device, float64) against mujoco_cpu.

Every simulator here has 4 environments and the scene with one block, so the suite compiles
the two jitted functions once (and JAX's persistent cache keeps them between runs)."""

import contextlib
import copy

import mujoco
import numpy as np
import pytest
import torch

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.sim import BlockConfig, SceneConfig, SimConfig, make_simulator
from padl.sim.scene import HULL_SIDES, build_scene_model

pytest.importorskip("jax", reason="the mjx extra is not installed")

N = 4
SCENE = SceneConfig(blocks=[BlockConfig("red", (1.2, 0.3))])


@contextlib.contextmanager
def beside_mujoco_cpu(backend: str):
    """(mujoco_cpu, `backend`), N environments of SCENE each."""
    cpu = make_simulator(SimConfig(num_envs=N, threads=1), SCENE)
    other = make_simulator(SimConfig(num_envs=N, backend=backend), SCENE)
    try:
        yield cpu, other
    finally:
        cpu.close()
        other.close()


@pytest.fixture(scope="module")
def sims():
    with beside_mujoco_cpu("mjx") as pair:
        yield pair


def _reference_states(seed: int, lift: float = 0.0):
    _, _, state = MotionLibrary(load_dataset()).reference_state_init(N, torch.Generator().manual_seed(seed))
    qpos, qvel = state.qpos.double().clone(), state.qvel.double().clone()
    qpos[:, 2] += lift
    return qpos, qvel


def _qpos_qvel(sim):
    saved = sim.save_physics_state()
    m = sim.model
    if sim.config.backend == "mjx":
        return saved[:, 1 : 1 + m.nq], saved[:, 1 + m.nq :]
    return saved[:, sim._qpos_at : sim._qpos_at + m.nq], saved[:, sim._qvel_at : sim._qvel_at + m.nv]


def step_both(sims, qpos, qvel, spread: float, seed: int, steps: int = 10):
    """Both simulators from the same states, the same PD targets (the pose +- `spread` rad);
    -> the largest qpos and qvel differences over the steps, and each step's contact flags."""
    cpu, other = sims
    for sim in sims:
        sim.reset(torch.arange(N), qpos, qvel)
    rng = np.random.default_rng(seed)
    low, high = cpu.layout.dof_low, cpu.layout.dof_high
    dq = dv = 0.0
    flags = []
    for _ in range(steps):
        targets = torch.as_tensor(np.clip(qpos.numpy()[:, 7:] + rng.uniform(-spread, spread, size=(N, 31)), low, high))
        cpu.step(targets)
        other.step(targets)
        (qa, va), (qb, vb) = _qpos_qvel(cpu), _qpos_qvel(other)
        dq, dv = max(dq, np.abs(qa - qb).max()), max(dv, np.abs(va - vb).max())
        flags.append((cpu.get_state().body_contact, other.get_state().body_contact))
    return dq, dv, flags


def test_parity_with_mujoco_cpu_over_ten_control_steps_in_flight(sims):
    """Mid-motion states lifted 3 m, PD targets up to 0.6 rad from the motion's pose (most servos
    saturate): the force-limited implicitfast integration agrees with C MuJoCo. These states and
    targets keep every body clear of the others; where boxes touch (feet, blocks), MJX's box
    contacts differ from C MuJoCo's (docs/scale.md)."""
    cpu, mjx = sims
    qpos, qvel = _reference_states(seed=2, lift=3.0)
    dq, dv, _ = step_both(sims, qpos, qvel, spread=0.6, seed=2)
    assert dq < 1e-8
    assert dv < 1e-6
    qa = _qpos_qvel(cpu)[0]
    assert np.abs(qa[:, 7:QPOS_SIZE] - qpos.numpy()[:, 7:]).max() > 0.3  # the servos moved the joints
    a, b = cpu.get_state(), mjx.get_state()
    for field in ("root_pos", "root_quat", "root_ang_vel", "dof_pos", "body_pos", "body_quat", "object_pos",
                  "object_ang_vel"):
        assert torch.allclose(getattr(a, field), getattr(b, field), atol=1e-5), field
    assert not b.body_contact.any() and not b.unstable.any()


def test_parity_needs_the_clamped_actuator_rule(sims):
    """MJX's own implicitfast step (the clamped servos' -kv kept) leaves C MuJoCo within one substep."""
    import jax

    from padl.sim.mjx import implicitfast_qacc

    cpu, _ = sims
    m = build_scene_model(SCENE, mjx_compatible=True)
    d = mujoco.MjData(m)
    qpos, qvel = _reference_states(seed=1, lift=3.0)
    d.qpos[:QPOS_SIZE], d.qvel[: QPOS_SIZE - 1] = qpos[0].numpy(), qvel[0].numpy()
    d.ctrl[:] = cpu.layout.dof_high
    mujoco.mj_forward(m, d)
    clamped = (d.actuator_force <= m.actuator_forcerange[:, 0]) | (d.actuator_force >= m.actuator_forcerange[:, 1])
    assert clamped.sum() > 10
    mass = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, mass)
    stepped = copy.copy(d)
    mujoco.mj_step(m, stepped)
    want = (stepped.qvel - d.qvel) / m.opt.timestep  # C MuJoCo's implicitfast acceleration
    moment = np.zeros((m.nu, m.nv))
    moment[np.arange(m.nu), m.jnt_dofadr[m.actuator_trnid[:, 0]]] = m.actuator_gear[:, 0]
    args = (mass, d.qfrc_smooth + d.qfrc_constraint, d.actuator_force, m.actuator_forcerange)
    rest = (m.actuator_biasprm[:, 2], moment, m.dof_damping, m.opt.timestep)
    exact = np.asarray(implicitfast_qacc(jax.numpy, *args, m.actuator_forcelimited.astype(bool), *rest))
    every = np.asarray(implicitfast_qacc(jax.numpy, *args, np.zeros(m.nu, bool), *rest))  # MJX's rule
    assert np.abs(exact - want).max() < 1e-6 * np.abs(want).max()
    assert np.abs(every - want).max() > 1e-2 * np.abs(want).max()


def test_reset_read_out_and_floor_contacts_match_mujoco_cpu(sims, rng):
    from tests.conftest import random_character_qpos

    cpu, mjx = sims
    qpos, qvel = _reference_states(seed=2)
    qpos[1:] = torch.as_tensor(random_character_qpos(rng, N - 1, cpu.model))
    qpos[1:, 2] = torch.as_tensor(rng.uniform(0.05, 0.4, size=N - 1))  # low: limbs on and through the floor
    blocks_q = torch.zeros(N, 1, 7, dtype=torch.float64)
    blocks_q[:, 0, :3] = torch.tensor([0.8, -0.4, 0.5])
    blocks_q[:, 0, 3:] = torch.tensor([0.9, 0.0, 0.0, 0.3])  # not unit: the reset normalises it
    for sim in sims:
        sim.reset(torch.arange(N), qpos, qvel, blocks_q)
    a, b = cpu.get_state(), mjx.get_state()
    assert a.body_contact[1:].sum() >= 3
    assert torch.equal(a.body_contact, b.body_contact)
    for field in ("root_pos", "root_lin_vel", "root_ang_vel", "dof_vel", "body_pos", "body_quat", "object_pos",
                  "object_quat"):
        assert torch.allclose(getattr(a, field), getattr(b, field), atol=1e-5), field
    assert b.character_obs is None and b.body_pos.device == mjx.device


def test_reset_by_mask_leaves_the_other_environments_alone(sims):
    _, mjx = sims
    qpos, qvel = _reference_states(seed=3, lift=2.0)
    mjx.reset(torch.arange(N), qpos, qvel)
    mjx.step(torch.zeros(N, 31))
    before = mjx.save_physics_state()
    standing = torch.as_tensor(default_qpos()).unsqueeze(0)
    mjx.reset(torch.tensor([2]), standing, torch.zeros(1, QPOS_SIZE - 1, dtype=torch.float64))
    after = mjx.save_physics_state()
    assert np.array_equal(np.delete(after, 2, 0), np.delete(before, 2, 0))
    assert np.allclose(after[2, 1 : 1 + QPOS_SIZE], default_qpos())
    assert torch.allclose(mjx.get_state().root_pos[2], torch.tensor([0.0, 0.0, 0.89]))
    # save / restore is exact
    mjx.restore_physics_state(before)
    assert np.array_equal(mjx.save_physics_state(), before)


def test_an_unstable_environment_restarts_and_is_reported(sims):
    _, mjx = sims
    standing = torch.as_tensor(default_qpos()).expand(N, QPOS_SIZE)
    qvel = torch.zeros(N, QPOS_SIZE - 1, dtype=torch.float64)
    qvel[1, 6 + 10] = 1e11
    mjx.reset(torch.arange(N), standing, qvel)
    mjx.step(torch.zeros(N, 31))
    st = mjx.get_state()
    assert st.unstable.tolist() == [False, True, False, False]
    assert torch.isfinite(st.dof_vel).all()
    mjx.step(torch.zeros(N, 31))
    assert not mjx.get_state().unstable.any()


def test_a_second_simulator_reuses_the_first_ones_traces_and_keeps_its_own_state(sims):
    """Simulators of one scene and batch size share their jitted functions: a new one traces
    nothing again, whatever the targets' precision, and stepping it leaves the other's
    environments where they were."""
    _, first = sims
    first.reset(torch.arange(N), *_reference_states(seed=4, lift=1.0))
    first.step(torch.zeros(N, 31))
    traces = (first._step_fn._cache_size(), first._reset_fn._cache_size())
    first.step(torch.zeros(N, 31, dtype=torch.float64))
    assert (first._step_fn._cache_size(), first._reset_fn._cache_size()) == traces
    kept = first.save_physics_state()
    with make_simulator(SimConfig(num_envs=N, backend="mjx"), SCENE) as second:
        second.step(torch.zeros(N, 31))
        assert second._step_fn is first._step_fn and second._reset_fn is first._reset_fn
        assert (first._step_fn._cache_size(), first._reset_fn._cache_size()) == traces
        assert np.array_equal(first.save_physics_state(), kept)
        assert not np.array_equal(second.save_physics_state()[:, 1:], kept[:, 1:])


def test_the_mjx_model_keeps_masses_and_the_shields_shape():
    a, b = build_scene_model(SCENE), build_scene_model(SCENE, mjx_compatible=True)
    assert b.nsensor == 0 and a.nq == b.nq and a.nv == b.nv
    for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    shield, hull = b.geom("shield"), b.geom("shield_hull")
    assert shield.contype == shield.conaffinity == 0 and hull.conaffinity == 0 and hull.contype == a.geom("shield").contype
    rot, rot_hull = np.zeros(9), np.zeros(9)
    mujoco.mju_quat2Mat(rot, shield.quat)
    mujoco.mju_quat2Mat(rot_hull, hull.quat)
    mesh = b.mesh("shield_hull").id
    verts = b.mesh_vert[b.mesh_vertadr[mesh] : b.mesh_vertadr[mesh] + b.mesh_vertnum[mesh]]
    local = (verts @ rot_hull.reshape(3, 3).T + hull.pos - shield.pos) @ rot.reshape(3, 3)  # the cylinder's frame
    radius, half = a.geom("shield").size[:2]
    assert len(verts) == 2 * HULL_SIDES
    assert np.allclose(np.abs(local[:, 2]), half, atol=1e-6)
    assert np.allclose(np.hypot(local[:, 0], local[:, 1]), radius, atol=1e-6)
