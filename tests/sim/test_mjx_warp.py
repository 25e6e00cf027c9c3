"""The mjx backend with MJX's Warp implementation (MuJoCo Warp on Warp's CPU device, float32)
against mujoco_cpu: the model as it is (contact sensors, the shield's cylinder), MuJoCo Warp's
own implicitfast step, and its fixed-size contact and constraint buffers."""

import numpy as np
import pytest
import torch

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.errors import PadlError
from padl.sim import SimConfig, make_simulator
from tests.sim.test_mjx import N, _qpos_qvel, _reference_states, beside_mujoco_cpu, step_both

pytest.importorskip("jax", reason="the mjx extra is not installed")
pytest.importorskip("warp", reason="the warp extra is not installed")


@pytest.fixture(scope="module")
def sims():
    with beside_mujoco_cpu("mjx:warp") as pair:
        yield pair


def test_warp_agrees_with_mujoco_cpu_in_flight(sims):
    """Mid-motion states lifted 3 m, most servos saturated: float32 round-off only (measured
    2e-4 rad after 10 control steps)."""
    qpos, qvel = _reference_states(seed=2, lift=3.0)
    dq, dv, _ = step_both(sims, qpos, qvel, spread=0.6, seed=2)
    assert dq < 2e-3 and dv < 5e-2
    assert np.abs(_qpos_qvel(sims[0])[0][:, 7:QPOS_SIZE] - qpos.numpy()[:, 7:]).max() > 0.3  # the joints moved
    a, b = sims[0].get_state(), sims[1].get_state()
    for field in ("root_pos", "root_quat", "dof_pos", "body_pos", "body_quat", "object_pos"):
        assert torch.allclose(getattr(a, field), getattr(b, field), atol=2e-3), field
    assert b.character_obs is None and not b.unstable.any()


def test_warp_agrees_with_mujoco_cpu_with_the_feet_on_the_floor(sims):
    """Standing, feet on the floor: MuJoCo Warp's box-plane contacts are C MuJoCo's (the JAX
    implementation's are not), so the two stay within float32 round-off and report the same
    floor contacts at every step."""
    standing = torch.as_tensor(default_qpos(), dtype=torch.float64).expand(N, QPOS_SIZE).clone()
    dq, dv, flags = step_both(sims, standing, torch.zeros(N, QPOS_SIZE - 1, dtype=torch.float64),
                              spread=0.1, seed=3)
    assert dq < 1e-5 and dv < 1e-3
    assert all(torch.equal(a, b) for a, b in flags)
    assert sum(int(a.sum()) for a, _ in flags) >= N * len(flags)  # feet on the floor most of the time


def test_warp_reset_contacts_match_mujoco_cpu(sims, rng):
    from tests.conftest import random_character_qpos

    cpu, warp = sims
    qpos, qvel = _reference_states(seed=2)
    qpos[1:] = torch.as_tensor(random_character_qpos(rng, N - 1, cpu.model))
    qpos[1:, 2] = torch.as_tensor(rng.uniform(0.05, 0.4, size=N - 1))  # low: limbs on and through the floor
    for sim in sims:
        sim.reset(torch.arange(N), qpos, qvel)
    a, b = cpu.get_state(), warp.get_state()
    assert a.body_contact[1:].sum() >= 3
    assert torch.equal(a.body_contact, b.body_contact)
    for field in ("root_pos", "root_quat", "dof_pos", "body_pos", "body_quat", "object_pos"):
        assert torch.allclose(getattr(a, field), getattr(b, field), atol=1e-5), field


@pytest.mark.parametrize("size, name", [({"naconmax": 1}, "naconmax"), ({"njmax": 2}, "njmax")])
def test_a_full_warp_buffer_is_a_clear_error(size, name):
    """Standing characters need more than 1 contact slot for all environments, and more than 2
    constraint rows each: MuJoCo Warp drops the rest and sets its overflow bits; get_state raises."""
    with make_simulator(SimConfig(num_envs=2, backend="mjx:warp", **size)) as sim:
        sim.get_state()  # the reset: standing, the feet just above the floor
        with pytest.raises(PadlError, match=rf"sim\.{name} = {size[name]}\): raise sim\.{name}"):
            for _ in range(3):
                sim.step(torch.zeros(2, 31))
                sim.get_state()


def test_warp_computes_in_float32_only():
    with pytest.raises(PadlError, match="float32 only"):
        make_simulator(SimConfig(num_envs=1, backend="mjx:warp", precision="float64"))


def test_padl_train_reports_a_full_buffer_in_one_line(tmp_path):
    """`--set sim.naconmax=1` reaches MuJoCo Warp; the overflow ends the run before anything is
    written, with one `padl: error:` line naming the setting."""
    from tests.test_cli import _run

    out = tmp_path / "run"
    res = _run("train", "--task", "skill", "--num-envs", "2", "--samples", "64", "--backend", "mjx:warp",
               "--set", "sim.naconmax=1", "--out", str(out), cwd=tmp_path)
    assert res.returncode == 2 and "Traceback" not in res.stderr and res.stdout == ""
    last = res.stderr.replace("\r", "\n").strip().splitlines()[-1]
    assert last.startswith("padl: error: mjx (warp): more contacts") and "sim.naconmax = 1" in last
    assert not out.exists()
