"""MJX backend: every environment batched on one JAX device (MuJoCo's own JAX implementation,
or MuJoCo Warp where `warp-lang` is installed; `SimConfig.impl`).

One jitted function advances all environments by one control step: `substeps` physics
steps in a `lax.fori_loop`, vmapped over the environments, then the read-out (body poses
at the new state, floor contacts, world angular velocities) packed into one float32 array
that torch takes over through DLPack without a copy (`SimConfig.state_device` "" keeps it on
JAX's device; the default, "cpu", where the environment layer runs, costs one copy of that
array per step on a GPU). A second jitted function applies
resets by mask (whole-batch arrays, so no shape ever recompiles) and reads out the reset
states. The two are shared by every simulator with the same substeps and implementation
(`_jitted`), with the model, its constants and the state as arguments: JAX traces them once
per process for each scene and batch size (about 10 s each), and its persistent compilation
cache (`SimConfig.compile_cache`) keeps the compiled programs between runs.

Exactness against `mujoco_cpu` (the JAX implementation):
- Physics. MJX's own implicitfast step keeps the velocity derivative (-kv) of actuators whose
  force is clamped by their force range; C MuJoCo (and MuJoCo Warp) drop it, since a clamped
  force no longer depends on velocity. On this model's force-limited PD servos the two differ
  by up to ~0.4 rad in one substep. The substep here is MJX's forward dynamics followed by
  the implicitfast velocity update written with C MuJoCo's rule (`implicitfast_qacc`) and
  MJX's semi-implicit Euler advance: one substep then agrees with C MuJoCo to ~1e-13 in float64.
- Model. MJX's JAX implementation has neither contact sensors nor cylinder-box collisions:
  it runs `build_scene_model(scene, mjx_compatible=True)` (no sensors, the shield's cylinder
  colliding as a 16-sided prism, same masses and inertias). Floor contact flags come from
  the contact data: a body touches the floor when one of its floor contacts has negative
  distance, evaluated, as the sensors are, at the start of the last substep.
- Instability. As C MuJoCo does, an environment whose acceleration turns non-finite or
  larger than 1e10 restarts from the model's default state; `SimState.unstable` reports it.

The Warp implementation (`impl: warp`, float32 only) steps the model as it is, with MuJoCo
Warp's own `mjx.step` (which drops clamped servos' -kv as C MuJoCo does), its contact sensors
(the floor contact flags, as mujoco_cpu's) and the shield's cylinder. Its contact and
constraint buffers have fixed sizes (`SimConfig.naconmax`, `SimConfig.njmax`); MuJoCo Warp
drops what does not fit and sets overflow bits, which `get_state` turns into an error.
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
from pathlib import Path

import mujoco
import numpy as np
import torch
from torch import Tensor

from padl.character.layout import BODY_NAMES, QPOS_SIZE, default_qpos, layout_from_model
from padl.errors import PadlError
from padl.sim.base import SimConfig, SimState, Simulator, check_character_first, check_sim_config
from padl.sim.scene import SceneConfig, block_body_name, build_scene_model

IMPLS = ("jax", "warp")
_MAX_ACC = 1e10  # C MuJoCo's mjMAXVAL: a larger acceleration restarts the environment
# MuJoCo Warp's overflow bits (mujoco_warp OverflowType) for buffers sized by SimConfig:
# constraints beyond njmax (NEFC, NJMAX_NNZ) and contacts beyond naconmax (BROADPHASE, NARROWPHASE)
_NJMAX_OVERFLOWS = (1 << 0) | (1 << 1)
_NACONMAX_OVERFLOWS = (1 << 2) | (1 << 3)
_BUFFER_OVERFLOWS = _NJMAX_OVERFLOWS | _NACONMAX_OVERFLOWS
# default buffer sizes: C MuJoCo counts at most 32 contacts and 116 constraint rows for this character
# thrown onto the floor under random targets (64 starts x 120 substeps); twice that
_NACON_PER_ENV = 64  # contacts, per environment (MJX's naconmax counts all environments together)
_NJ_PER_ENV = 256  # constraint rows of each environment (MJX's njmax)


def default_compile_cache() -> Path:
    """Where compiled XLA programs persist between runs: $PADL_CACHE_DIR/jax or ~/.cache/padl/jax."""
    root = os.environ.get("PADL_CACHE_DIR") or Path.home() / ".cache" / "padl"
    return Path(root) / "jax"


def _import_jax(config: SimConfig):
    try:
        import jax

        with contextlib.redirect_stdout(io.StringIO()):  # MJX prints to stdout when Warp is absent
            from mujoco import mjx
    except ImportError as e:
        raise PadlError(f"the mjx backend needs the mjx extra (pip install 'padl[mjx]'): {e}") from None
    precision = config.precision  # one of PRECISIONS (`check_sim_config`)
    if precision == "auto":  # MJX's Warp implementation computes in float32 only
        precision = "float64" if jax.default_backend() == "cpu" and config.impl == "jax" else "float32"
    if precision == "float64" and config.impl == "warp":
        raise PadlError("sim.impl warp computes in float32 only: set sim.precision to float32 or auto")
    if precision == "float64":
        jax.config.update("jax_enable_x64", True)  # process-wide: float32 trees are cast explicitly below
    cache = Path(config.compile_cache) if config.compile_cache else default_compile_cache()
    try:
        cache.mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", str(cache))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    except OSError:
        pass  # no writable cache: every run compiles
    return jax, mjx, precision


def _quiet_warp() -> None:
    """Warp imported, with its banner and module-load lines kept off stdout (`--json` output)."""
    try:
        import warp
    except ImportError as e:
        raise PadlError(f"sim.impl warp needs the warp extra (pip install 'padl[warp]'): {e}") from None
    warp.config.log_level = warp.LOG_WARNING


# --- pure functions (JAX) ----------------------------------------------------------------------
def implicitfast_qacc(jnp, mass, qfrc, force, forcerange, forcelimited, bias_vel, moment, dof_damping, dt):
    """C MuJoCo's implicitfast acceleration: solve (M - dt D) qacc = qfrc with D = d qfrc / d qvel
    = sum over actuators of moment^T bias_vel moment - diag(dof_damping), where an actuator whose
    force sits at either end of its force range contributes nothing. All arrays of one environment:
    mass (nv,nv), qfrc (nv,), force (nu,), forcerange (nu,2), forcelimited (nu,) bool, bias_vel (nu,),
    moment (nu,nv), dof_damping (nv,)."""
    import jax.scipy.linalg as jsl

    free = ~forcelimited | ((force > forcerange[:, 0]) & (force < forcerange[:, 1]))
    qderiv = moment.T @ (moment * (bias_vel * free)[:, None]) - jnp.diag(dof_damping)
    factor = jsl.cho_factor(mass - dt * qderiv)
    return jsl.cho_solve(factor, qfrc)


def _quat_rotate(jnp, q, v):
    """Rotate vectors v (...,3) by unit quaternions q (...,4), (w, x, y, z)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * jnp.cross(u, v)
    return v + w * t + jnp.cross(u, t)


class MjxSimulator(Simulator):
    def __init__(self, config: SimConfig, scene: SceneConfig | None = None):
        scene = scene or SceneConfig()
        check_sim_config(config)
        if config.impl not in IMPLS:
            raise PadlError(f"sim.impl must be one of {', '.join(IMPLS)}, got {config.impl!r}")
        jax, mjx, precision = _import_jax(config)
        self._jax, self._mjx = jax, mjx
        import jax.numpy as jnp

        self._jnp = jnp
        self.config = config
        self.model = build_scene_model(scene)  # the C model: renderers and `full_qpos` users read it
        self.mjx_model = mm = build_scene_model(scene, mjx_compatible=config.impl == "jax")
        self.layout = layout_from_model(mm)
        check_character_first(self.layout)
        self.num_envs = n = config.num_envs
        self.substeps = config.substeps
        self.control_dt = float(mm.opt.timestep) * config.substeps
        self.object_names = tuple(b.label for b in scene.blocks)
        self.num_objects = len(self.object_names)
        self.dtype = jnp.float64 if precision == "float64" else jnp.float32
        self.jax_device = jax.devices()[0]
        self.device = torch.device(config.state_device) if config.state_device else _torch_device(self.jax_device)

        obj_q = [int(mm.jnt_qposadr[mm.joint(block_body_name(c)).id]) for c in self.object_names]
        obj_v = [int(mm.jnt_dofadr[mm.joint(block_body_name(c)).id]) for c in self.object_names]
        self._obj_qpos_idx = np.asarray(obj_q, dtype=np.int64).reshape(-1, 1) + np.arange(7)  # (K,7)
        self._obj_qvel_idx = np.asarray(obj_v, dtype=np.int64).reshape(-1, 1) + np.arange(6)  # (K,6)
        # the same as torch indices into a read-out row's qpos / qvel, for `_read_state`
        self._obj_q_cols = torch.as_tensor(self._obj_qpos_idx.reshape(-1))
        self._obj_v_cols = torch.as_tensor(self._obj_qvel_idx.reshape(-1))

        try:
            if config.impl == "warp":
                _quiet_warp()
                mx = mjx.put_model(mm, impl="warp")
                # padl reads the overflow bits itself (`_check_buffers`): no kernel printing on stdout
                mx = mx.replace(opt=mx.opt.replace(_impl=mx.opt._impl.replace(warn_overflow=0)))
                d0 = mjx.make_data(mm, impl="warp", naconmax=config.naconmax or _NACON_PER_ENV * n,
                                   njmax=config.njmax or _NJ_PER_ENV)
                self._buffers = {"naconmax": d0._impl.naconmax, "njmax": d0._impl.njmax}
            else:
                mx = mjx.put_model(mm)
                d0 = mjx.make_data(mx)
        except (ImportError, NotImplementedError, ValueError, RuntimeError) as e:
            raise PadlError(f"mjx ({config.impl}) cannot run this scene: {e}") from None
        cast = self._cast
        self._mx = cast(mx)
        # the default state an unstable environment restarts from
        self._d0 = cast(d0)
        self._params = self._actuator_params(mm) if config.impl == "jax" else None
        self._table = self._scene_table(mm)
        self._jit_inputs()
        self._step_fn, self._reset_fn = _jitted(self.substeps, config.impl == "jax")

        self._data = jax.vmap(lambda _: self._d0)(jnp.arange(n))
        self._readout = self._overflow = None
        self._unstable = jnp.zeros(n, dtype=bool)
        self._qpos0 = np.asarray(mm.qpos0, dtype=np.float64)
        standing = torch.as_tensor(default_qpos(), dtype=torch.float64).expand(n, QPOS_SIZE)
        self.reset(torch.arange(n), standing, torch.zeros(n, QPOS_SIZE - 1, dtype=torch.float64))

    def _cast(self, tree):
        """`tree` with every floating-point array in this simulator's precision."""
        jnp = self._jnp

        def leaf(x):  # the device arrays only: numpy leaves are MJX's static model data
            if isinstance(x, self._jax.Array) and jnp.issubdtype(x.dtype, jnp.floating):
                return jnp.asarray(x, dtype=self.dtype)
            return x

        return self._jax.tree_util.tree_map(leaf, tree)

    # --- model constants ---------------------------------------------------------------------
    def _actuator_params(self, m: mujoco.MjModel) -> dict:
        """The constants of `implicitfast_qacc`; the backend's exact update covers joint-driven
        actuators with fixed gains and affine biases (position and velocity servos, motors)."""
        jnt = mujoco.mjtTrn.mjTRN_JOINT
        if (np.any(m.actuator_trntype != jnt) or np.any(m.actuator_gaintype != mujoco.mjtGain.mjGAIN_FIXED)
                or np.any(m.actuator_dyntype != mujoco.mjtDyn.mjDYN_NONE)):
            raise PadlError("the mjx backend steps joint actuators with fixed gains and no activation dynamics only")
        moment = np.zeros((m.nu, m.nv))
        for i in range(m.nu):
            moment[i, m.jnt_dofadr[m.actuator_trnid[i, 0]]] = m.actuator_gear[i, 0]
        affine = m.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE
        jnp, dt = self._jnp, self.dtype
        return {"moment": jnp.asarray(moment, dt), "bias_vel": jnp.asarray(m.actuator_biasprm[:, 2] * affine, dt),
                "forcerange": jnp.asarray(m.actuator_forcerange, dt),
                "forcelimited": jnp.asarray(m.actuator_forcelimited.astype(bool)),
                "dof_damping": jnp.asarray(m.dof_damping, dt)}

    def _scene_table(self, m: mujoco.MjModel) -> dict:
        """The scene's indices that the shared functions (`_jitted`) take as an argument: for
        `contacts`, the floor's geom id and each geom's character body (0..B-1, or B for the floor,
        the blocks and the world); for `read_out`, the blocks' qpos and qvel indices."""
        body = m.geom_bodyid.astype(np.int64) - 1
        body[(body < 0) | (body >= len(BODY_NAMES))] = len(BODY_NAMES)
        table = {"floor": self._jnp.asarray(m.geom("floor").id), "geom_body": self._jnp.asarray(body)}
        if self.config.impl == "warp":  # the Warp implementation keeps the model's contact sensors
            table["sensor_adr"] = self._jnp.asarray([int(m.sensor_adr[m.sensor(f"contact_{b}").id])
                                                     for b in BODY_NAMES])
        table["obj_q"] = self._jnp.asarray(self._obj_qpos_idx)
        table["obj_v"] = self._jnp.asarray(self._obj_qvel_idx)
        return table

    def _jit_inputs(self) -> None:
        """The model as the shared step takes it (`_jitted`): in the JAX implementation, MJX's own
        Euler damping off, since `implicitfast_qacc`'s velocity update already covers it."""
        if self.config.impl == "jax":
            flags = self._mx.opt.disableflags | self._mjx.DisableBit.EULERDAMP
            self._mx = self._mx.replace(opt=self._mx.opt.replace(disableflags=flags))

    # --- Simulator hooks -----------------------------------------------------------------------
    def _to_jax(self, t: Tensor):
        """A torch tensor as a JAX array on this simulator's device (DLPack: no copy where both agree)."""
        return self._jax.device_put(self._jnp.from_dlpack(t.detach().contiguous()), self.jax_device)

    def _advance(self, pd_targets: Tensor) -> None:
        # in the simulator's precision whatever the caller's: float32 and float64 targets would
        # otherwise each trace and compile the step
        targets = self._to_jax(pd_targets).astype(self.dtype)
        self._data, self._readout, self._unstable, self._overflow = self._step_fn(
            self._mx, self._params, self._table, self._d0, self._data, targets)

    def _check_buffers(self) -> None:
        """A clear error where the Warp implementation ran out of contact or constraint slots (it
        would drop contacts or constraints and go on)."""
        if self.config.impl != "warp" or self._overflow is None:
            return
        bits = int(np.bitwise_or.reduce(np.asarray(self._overflow)))
        if bits & _NACONMAX_OVERFLOWS:
            raise PadlError(f"mjx (warp): more contacts than the contact buffer holds (sim.naconmax = "
                            f"{self._buffers['naconmax']}): raise sim.naconmax")
        if bits & _NJMAX_OVERFLOWS:
            raise PadlError(f"mjx (warp): more constraints than the constraint buffer holds (sim.njmax = "
                            f"{self._buffers['njmax']}): raise sim.njmax")

    def _step(self, pd_targets: Tensor) -> None:
        self._advance(pd_targets)

    def _step_physics_only(self, pd_targets: Tensor) -> None:
        self._advance(pd_targets)

    def _reset_envs(self, env_ids, qpos, qvel, object_qpos, object_qvel) -> None:
        m, n = self.mjx_model, self.num_envs
        ids = env_ids.cpu().numpy()
        full_q = np.repeat(self._qpos0[None], n, axis=0)
        full_v = np.zeros((n, m.nv))
        rows_q = np.repeat(self._qpos0[None], len(ids), axis=0)
        rows_v = np.zeros((len(ids), m.nv))
        rows_q[:, :QPOS_SIZE] = qpos.detach().cpu().double().numpy()
        rows_v[:, : QPOS_SIZE - 1] = qvel.detach().cpu().double().numpy()
        if object_qpos is not None:
            rows_q[:, self._obj_qpos_idx.reshape(-1)] = object_qpos.detach().cpu().double().numpy().reshape(len(ids), -1)
        if object_qvel is not None:
            rows_v[:, self._obj_qvel_idx.reshape(-1)] = object_qvel.detach().cpu().double().numpy().reshape(len(ids), -1)
        quat_at = np.asarray([3, *self._obj_qpos_idx[:, 3]]).reshape(-1, 1) + np.arange(4)
        quats = rows_q[:, quat_at]
        rows_q[:, quat_at] = quats / np.linalg.norm(quats, axis=-1, keepdims=True)
        full_q[ids], full_v[ids] = rows_q, rows_v
        mask = np.zeros(n, dtype=bool)
        mask[ids] = True
        self._apply_reset(mask, full_q, full_v)

    def _apply_reset(self, mask: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        jnp = self._jnp
        data, readout = self._reset_fn(self._mx, self._table, self._data, jnp.asarray(mask),
                                       jnp.asarray(qpos, self.dtype), jnp.asarray(qvel, self.dtype))
        keep = jnp.asarray(mask)[:, None]
        self._readout = readout if self._readout is None else jnp.where(keep, readout, self._readout)
        self._data = data
        self._unstable = self._unstable & ~jnp.asarray(mask)

    def _read_state(self) -> SimState:
        self._check_buffers()
        m, n, nb, k = self.mjx_model, self.num_envs, len(BODY_NAMES), self.num_objects
        buf = torch.from_dlpack(self._readout).to(self.device)  # a no-op where JAX's device is that device
        cols, at = {}, 0
        for key, w in (("qpos", m.nq), ("qvel", m.nv), ("xpos", 3 * nb), ("xquat", 4 * nb), ("ang", 3),
                       ("contact", nb), ("obj_ang", 3 * k)):
            cols[key] = buf[:, at : at + w]
            at += w
        qpos, qvel = cols["qpos"], cols["qvel"]
        object_qpos, object_qvel = qpos[:, self._obj_q_cols].reshape(n, k, 7), qvel[:, self._obj_v_cols].reshape(n, k, 6)
        return SimState(
            root_pos=qpos[:, 0:3], root_quat=qpos[:, 3:7], root_lin_vel=qvel[:, 0:3], root_ang_vel=cols["ang"],
            dof_pos=qpos[:, 7:QPOS_SIZE], dof_vel=qvel[:, 6 : QPOS_SIZE - 1],
            body_pos=cols["xpos"].reshape(n, nb, 3), body_quat=cols["xquat"].reshape(n, nb, 4),
            body_contact=cols["contact"] > 0.5,
            object_pos=object_qpos[..., 0:3], object_quat=object_qpos[..., 3:7], object_lin_vel=object_qvel[..., 0:3],
            object_ang_vel=cols["obj_ang"].reshape(n, k, 3),
            character_obs=None, unstable=torch.from_dlpack(self._unstable).to(self.device).clone(),
        )

    def synchronize(self) -> None:
        self._jax.block_until_ready((self._data, self._readout))

    def save_physics_state(self) -> np.ndarray:
        """(N, 1 + nq + nv) float64: time, qpos, qvel of every environment."""
        d = self._data
        return np.concatenate([np.asarray(d.time, np.float64)[:, None], np.asarray(d.qpos, np.float64),
                               np.asarray(d.qvel, np.float64)], axis=1)

    def restore_physics_state(self, saved: np.ndarray, read_out: bool = True) -> None:
        m = self.mjx_model
        saved = np.asarray(saved, dtype=np.float64)
        if saved.shape != (self.num_envs, 1 + m.nq + m.nv):
            raise PadlError(f"physics state must have shape {(self.num_envs, 1 + m.nq + m.nv)}, got {saved.shape}")
        self._apply_reset(np.ones(self.num_envs, dtype=bool), saved[:, 1 : 1 + m.nq], saved[:, 1 + m.nq :])
        time = self._data.time  # same dtype and weak type: a changed leaf type would recompile the step
        # committed to the device as jit outputs are: an uncommitted leaf would compile the step again
        clock = self._jax.device_put(self._jnp.asarray(saved[:, 0], time.dtype).reshape(time.shape), self.jax_device)
        self._data = self._data.replace(time=clock)

    def full_qpos(self, env: int) -> np.ndarray:
        """The complete qpos of one environment (character and objects), for rendering."""
        return np.asarray(self._data.qpos[env], dtype=np.float64)


@functools.lru_cache(maxsize=None)
def _jitted(substeps: int, exact: bool):
    """The jitted (step, reset) pair of every simulator with these settings. Shared, so that
    JAX traces them once per process for each scene and batch size, not once per simulator
    (about 10 s each); the model, the constants and the state are their arguments.
    `exact`: the JAX implementation (its own velocity update, floor contacts from contact data);
    otherwise the Warp implementation's `mjx.step` and contact sensors."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    nb = len(BODY_NAMES)

    def substep(mx, params, d):
        if not exact:
            return mjx.step(mx, d)
        d = mjx.forward(mx, d)
        qacc = implicitfast_qacc(
            jnp, mjx.full_m(mx, d), d.qfrc_smooth + d.qfrc_constraint, d.actuator_force, params["forcerange"],
            params["forcelimited"], params["bias_vel"], params["moment"], params["dof_damping"], mx.opt.timestep)
        return mjx.euler(mx, d.replace(qacc=qacc))

    def restart_if_bad(d, d0, bad_before):
        bad = ~(jnp.all(jnp.isfinite(d.qacc)) & jnp.all(jnp.abs(d.qacc) < _MAX_ACC)
                & jnp.all(jnp.isfinite(d.qpos)) & jnp.all(jnp.isfinite(d.qvel)))
        pick = lambda a, b: jnp.where(bad, a, b)  # noqa: E731
        d = d.replace(qpos=pick(d0.qpos, d.qpos), qvel=pick(d0.qvel, d.qvel), time=pick(d0.time, d.time),
                      qacc_warmstart=pick(d0.qacc_warmstart, d.qacc_warmstart))
        return d, bad_before | bad

    def contacts(d, table):
        """(B,) 1.0 where a character body touches the floor: the Warp implementation's contact
        sensors (as mujoco_cpu's), or, in the JAX implementation, one of the body's contacts with
        the floor has negative distance (it keeps a slot per candidate contact)."""
        if not exact:
            return (d.sensordata[table["sensor_adr"]] > 0).astype(d.qpos.dtype)
        g1, g2 = d._impl.contact.geom[:, 0], d._impl.contact.geom[:, 1]
        with_floor = (g1 == table["floor"]) | (g2 == table["floor"])
        other = jnp.where(g1 == table["floor"], g2, g1)
        hit = with_floor & (d._impl.contact.dist < 0)
        body = jnp.where(hit, table["geom_body"][other], nb)
        return jnp.zeros(nb + 1, d.qpos.dtype).at[body].max(1.0)[:nb]

    def read_out(d, flags, table):
        """One float32 row: qpos | qvel | body pos | body quat | root world angular velocity |
        floor contacts | blocks' world angular velocities."""
        parts = [d.qpos, d.qvel, d.xpos[1 : 1 + nb].reshape(-1), d.xquat[1 : 1 + nb].reshape(-1),
                 _quat_rotate(jnp, d.qpos[3:7], d.qvel[3:6]), flags]
        if table["obj_q"].shape[0]:
            parts.append(_quat_rotate(jnp, d.qpos[table["obj_q"][:, 3:7]], d.qvel[table["obj_v"][:, 3:6]]).reshape(-1))
        return jnp.concatenate(parts).astype(jnp.float32)

    def env_step(mx, params, table, d0):
        """One environment's control step towards PD targets c -> (data, read-out, unstable)."""

        def one(d, c):
            d = d.replace(ctrl=d.ctrl.at[: c.shape[0]].set(c.astype(d.ctrl.dtype)))

            def body(_, carry):
                return restart_if_bad(substep(mx, params, carry[0]), d0, carry[1])

            d, bad = jax.lax.fori_loop(0, substeps, body, (d, jnp.asarray(False)))
            flags = contacts(d, table)
            # the Warp implementation's buffer overflows (bits that stay set); none in the JAX one
            overflow = d._impl.overflow.reshape(-1)[0] & _BUFFER_OVERFLOWS if not exact else jnp.int32(0)
            return d, read_out(mjx.kinematics(mx, d), flags, table), bad, overflow

        return one

    def step_all(mx, params, table, d0, data, ctrl):
        return jax.vmap(env_step(mx, params, table, d0))(data, ctrl)

    def reset_all(mx, table, data, mask, qpos, qvel):
        def one(d, hit, q, v):
            d = d.replace(qpos=jnp.where(hit, q.astype(d.qpos.dtype), d.qpos),
                          qvel=jnp.where(hit, v.astype(d.qvel.dtype), d.qvel),
                          qacc_warmstart=jnp.where(hit, jnp.zeros_like(d.qacc_warmstart), d.qacc_warmstart))
            if exact:
                k = mjx.kinematics(mx, d)
                flags = contacts(mjx.collision(mx, k), table)
            else:  # the Warp implementation collides and evaluates sensors in a whole forward pass only
                k = mjx.forward(mx, d)
                flags = contacts(k, table)
            return d, read_out(k, flags, table)

        return jax.vmap(one)(data, mask, qpos, qvel)

    return jax.jit(step_all), jax.jit(reset_all)


def _torch_device(device) -> torch.device:
    """The torch device of a JAX device (DLPack hands tensors over on the same one)."""
    if device.platform == "gpu":
        return torch.device("cuda", device.id)
    return torch.device("cpu")


__all__ = ["IMPLS", "MjxSimulator", "default_compile_cache", "implicitfast_qacc"]
