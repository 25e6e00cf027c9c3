"""C MuJoCo backend.

Physics: every control step, `threads` threads take chunks of environments in turn
(about four chunks per thread, so that uneven contact work evens out, as
`mujoco.rollout`'s own thread pool does); one `mujoco.rollout` call steps a
chunk `substeps` times in C, reading and writing whole state arrays, so no
Python runs per environment or per substep (`padl.sim.spin_pool` runs the
threads).

Body poses and the character observation: a stepped chunk's kinematics
waits in a queue; a thread steps chunks while any are left, then takes the
waiting kinematics, so they fill the time it would otherwise spend waiting for
the others' last chunks. A thread stages a chunk with its own kinematics-only
model holding copies of the character (`padl.sim.batch_kinematics`: one C
call, body poses and sensors copied out); once every chunk is staged, one pass
over all environments turns the sensors into character observations
(numpy operations hold the interpreter lock, so they run over whole columns
once per step rather than per chunk), straight into a float32 read-out buffer
that `get_state` copies once and hands out as views. Every field is bitwise
the same whatever the threads and chunks.

Contacts: the model's contact sensors, evaluated by MuJoCo at the start of the
last substep; for a freshly reset environment, at its reset state by the small
kinematics model of resets (its copies collide with the floor only, under the
character model's own filters and contact sensors).

Instability: when MuJoCo meets a NaN or huge acceleration it restarts that
environment from the model's default state and sets its clock back to 0 (and a
rollout that stops on another warning repeats its last state). Reset
environments start their clock at `_RESET_TIME` > 0, so a step whose clock did
not advance by exactly one control step is reported in `SimState.unstable`
(the environment layer ends those episodes).
"""

from __future__ import annotations

import os
import threading

import mujoco
import numpy as np
import torch
from mujoco import rollout
from torch import Tensor

from padl.cache import BoundedDict
from padl.character.layout import BODY_NAMES, QPOS_SIZE, default_qpos, layout_from_model
from padl.character.rotations import quat_rotate
from padl.sim.base import SimConfig, SimState, Simulator, check_character_first, check_sim_config
from padl.sim.batch_kinematics import STAGED_SIZE, BatchKinematics, heading_observation
from padl.sim.scene import SceneConfig, block_body_name, build_scene_model
from padl.sim.spin_pool import SpinPool

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
_RESET_TIME = 1.0  # seconds on an environment's clock after a reset (a physics restart sets it to 0)
_RESET_CACHE_SIZE = 64  # reset states whose read-outs are kept


class MujocoCpuSimulator(Simulator):
    def __init__(self, config: SimConfig, scene: SceneConfig | None = None, chunk_size: int = 0):
        scene = scene or SceneConfig()
        check_sim_config(config)
        self.config = config
        self.model = m = build_scene_model(scene)
        self.layout = layout_from_model(m)
        check_character_first(self.layout)
        self.num_envs = n = config.num_envs
        self.substeps = config.substeps
        self.control_dt = float(m.opt.timestep) * config.substeps
        self.object_names = tuple(b.label for b in scene.blocks)
        self.num_objects = len(self.object_names)

        # state vector layout (time, qpos, qvel, ...), checked against MuJoCo
        self._nstate = mujoco.mj_stateSize(m, _STATE)
        self._qpos_at = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
        self._qvel_at = self._qpos_at + m.nq
        scratch = mujoco.MjData(m)
        self._template = np.zeros(self._nstate)
        mujoco.mj_getState(m, scratch, self._template, _STATE)
        self._template[0] = _RESET_TIME
        if not np.allclose(self._template[self._qpos_at : self._qpos_at + m.nq], m.qpos0):
            raise RuntimeError("unexpected MuJoCo state layout")

        self._obj_qadr = [int(m.jnt_qposadr[m.joint(block_body_name(c)).id]) for c in self.object_names]
        self._obj_vadr = [int(m.jnt_dofadr[m.joint(block_body_name(c)).id]) for c in self.object_names]
        self._obj_qpos_idx = np.asarray(self._obj_qadr, dtype=np.int64).reshape(-1, 1) + np.arange(7)  # (K,7)
        self._obj_qvel_idx = np.asarray(self._obj_vadr, dtype=np.int64).reshape(-1, 1) + np.arange(6)  # (K,6)
        # state-row columns a reset writes: the blocks' qpos / qvel, and the unit quaternions
        self._obj_q_cols = (self._qpos_at + self._obj_qpos_idx).reshape(-1)
        self._obj_v_cols = (self._qvel_at + self._obj_qvel_idx).reshape(-1)
        self._quat_cols = self._qpos_at + 3 + np.asarray([0, *self._obj_qadr]).reshape(-1, 1) + np.arange(4)
        contact_adr = [int(m.sensor_adr[m.sensor(f"contact_{b}").id]) for b in BODY_NAMES]
        if contact_adr != list(range(contact_adr[0], contact_adr[0] + len(BODY_NAMES))):
            raise ValueError("contact sensors must be consecutive, in body order")
        self._contact_slice = slice(contact_adr[0], contact_adr[0] + len(BODY_NAMES))

        threads = config.threads or os.cpu_count() or 1
        self.threads = max(1, min(threads, n))
        self._pool = SpinPool(helpers=self.threads - 1)
        # chunks of environments the threads take in turn (about four per thread, so an uneven
        # share of contacts evens out), each stepped by one rollout call and read out at once
        size = max(1, min(chunk_size or -(-n // (4 * self.threads)), n))
        self._chunks = [slice(a, min(a + size, n)) for a in range(0, n, size)]
        self._rollouts = [rollout.Rollout(nthread=0) for _ in range(self.threads)]
        self._thread_datas = [[mujoco.MjData(m)] for _ in range(self.threads)]
        self._models = [m] * n
        self._next_chunk = iter(())
        self._waiting: list[int] = []  # stepped chunks whose kinematics are still to stage
        self._chunk_lock = threading.Lock()
        self._read_out = False
        self._clock = np.zeros(n)  # each environment's clock before the step

        self._state = np.repeat(self._template[None], n, axis=0)
        self._ctrl = np.zeros((n, self.substeps, m.nu))
        self._out_state = np.zeros((n, self.substeps, self._nstate))
        self._out_sensors = np.zeros((n, self.substeps, m.nsensordata))
        self._unstable = np.zeros(n, dtype=bool)

        # one kinematics model per thread for its chunks' read-outs, a small one (with floor
        # contacts) for the few environments a reset touches
        self._kinematics = [BatchKinematics(size) for _ in range(self.threads)]
        self._reset_kinematics = BatchKinematics(max(1, min(8, n)), contacts=True)
        self._reset_cache: BoundedDict[bytes, np.ndarray] = BoundedDict(_RESET_CACHE_SIZE)  # state bytes -> read-out
        # One float32 read-out row per environment, filled after each step:
        # [qpos | qvel | body pos | body quat | root angular velocity | character observation | contacts |
        #  blocks' world angular velocity].
        # get_state copies it once and hands out views.
        nb, no = len(BODY_NAMES), self._kinematics[0].obs_size
        widths = {"qpos": m.nq, "qvel": m.nv, "xpos": 3 * nb, "xquat": 4 * nb, "ang": 3, "obs": no, "contact": nb,
                  "obj_ang": 3 * self.num_objects}
        self._cols, at = {}, 0
        for key, w in widths.items():
            self._cols[key] = slice(at, at + w)
            at += w
        self._readout = np.zeros((n, at), dtype=np.float32)
        self._staged = np.zeros((n, STAGED_SIZE))  # the stepped chunks' staged sensors
        self._tolerance = 0.5 * m.opt.timestep  # s, on the clock's advance by one control step
        self._readout_block_views = self._readout_views(self._readout)
        self._chunk_views = [self._readout_views(self._readout[c]) for c in self._chunks]
        if not all(np.shares_memory(v, self._readout) for views in self._chunk_views for v in views):
            raise RuntimeError("read-out views must share the buffer")
        self._jobs = [self._thread_job(i) for i in range(self.threads)]
        self._no_objects = (np.zeros((n, 0, 3), np.float32), np.zeros((n, 0, 4), np.float32),
                            np.zeros((n, 0, 3), np.float32), np.zeros((n, 0, 3), np.float32))

        standing = torch.as_tensor(default_qpos(), dtype=torch.float64).expand(n, QPOS_SIZE)
        self.reset(torch.arange(n), standing, torch.zeros(n, QPOS_SIZE - 1, dtype=torch.float64))

    # --- stepping -------------------------------------------------------------
    # Each thread steps chunks while any are left (one GIL-free rollout call each) and,
    # on a full step, queues their kinematics; then it stages waiting chunks, the most
    # recently stepped first, until none is left: a thread out of chunks to step stages
    # the others' chunks instead of waiting for their last ones.
    def _thread_job(self, i: int):
        runner, datas, kinematics, nstep = self._rollouts[i], self._thread_datas[i], self._kinematics[i], self.substeps

        def job() -> None:
            while True:
                with self._chunk_lock:
                    k = next(self._next_chunk, None)
                    r = self._waiting.pop() if k is None and self._waiting else None
                if k is not None:
                    c = self._chunks[k]
                    self._clock[c] = self._state[c, 0]
                    runner.rollout(self._models[c], datas, self._state[c], self._ctrl[c], nstep=nstep,
                                   skip_checks=True, state=self._out_state[c], sensordata=self._out_sensors[c])
                    self._state[c] = self._out_state[c, -1]
                    if self._read_out:
                        with self._chunk_lock:
                            self._waiting.append(k)
                elif r is not None:
                    c = self._chunks[r]
                    self._stage(self._state[c], self._chunk_views[r], self._staged[c], kinematics)
                else:
                    return

        return job

    def _advance(self, pd_targets: Tensor, read_out: bool) -> None:
        self._ctrl[:, :, : self.layout.num_dofs] = _numpy(pd_targets)[:, None, :]
        self._read_out = read_out
        self._next_chunk = iter(range(len(self._chunks)))
        self._waiting.clear()  # none left over from a step that raised
        self._pool.run(self._jobs)
        if read_out:
            # a restart sets the clock back to 0; a rollout that stopped early on another warning
            # leaves it short: either way the step did not advance by one control step
            self._unstable[:] = np.abs(self._state[:, 0] - self._clock - self.control_dt) > self._tolerance
            self._finish(self._state, self._readout, self._readout_block_views, self._staged,
                         sensors=self._out_sensors[:, -1])

    def _step(self, pd_targets: Tensor) -> None:
        self._advance(pd_targets, read_out=True)

    def _step_physics_only(self, pd_targets: Tensor) -> None:
        self._advance(pd_targets, read_out=False)

    def _fill_readout(self, states: np.ndarray, out: np.ndarray, views: tuple[np.ndarray, ...],
                      kinematics: BatchKinematics) -> None:
        """Read-out rows `out` (M, W) of MuJoCo states `states` (M, nstate): body poses, character
        observations, contact flags (evaluated at those states by `kinematics`, a model with
        contacts), ...; `views` = `_readout_views(out)`."""
        staged = np.empty((len(states), STAGED_SIZE))
        self._stage(states, views, staged, kinematics, contacts=out[:, self._cols["contact"]])
        self._finish(states, out, views, staged)

    def _stage(self, states: np.ndarray, views: tuple[np.ndarray, ...], staged: np.ndarray,
               kinematics: BatchKinematics, contacts: np.ndarray | None = None) -> None:
        """The per-chunk half of a read-out: body poses into `views`, the staged sensors into
        `staged` (M, STAGED_SIZE), contact flags into `contacts` if given (`BatchKinematics.stage`)."""
        q0 = self._qpos_at
        kinematics.stage(states[:, q0 : q0 + QPOS_SIZE], views[0], views[1], staged, contacts)

    def _finish(self, states: np.ndarray, out: np.ndarray, views: tuple[np.ndarray, ...], staged: np.ndarray,
                sensors: np.ndarray | None = None) -> None:
        """The rest of a read-out, over all its rows at once: the character observations and root
        angular velocities from `staged`, qpos, qvel, the blocks' angular velocities and, from
        `sensors` (the rollout's, of those rows) if given, the contact flags."""
        q0, v0, c = self._qpos_at, self._qvel_at, self._cols
        qpos, qvel = states[:, q0 : q0 + self.model.nq], states[:, v0 : v0 + self.model.nv]
        heading_observation(qpos[:, :QPOS_SIZE], qvel[:, : QPOS_SIZE - 1], staged, views[2], views[3])
        out[:, c["qpos"]] = qpos
        out[:, c["qvel"]] = qvel
        if sensors is not None:
            out[:, c["contact"]] = sensors[:, self._contact_slice] > 0
        if self.num_objects:  # MuJoCo's free-joint angular velocity is in the body frame; report the world's
            state = torch.from_numpy(states)
            ang = quat_rotate(state[:, q0 + self._obj_qpos_idx[:, 3:7]], state[:, v0 + self._obj_qvel_idx[:, 3:6]])
            out[:, c["obj_ang"]] = ang.reshape(len(state), -1).numpy()

    def _readout_views(self, out: np.ndarray) -> tuple[np.ndarray, ...]:
        """Body positions, body quaternions, root angular velocity and observation columns of
        read-out rows `out` (views)."""
        c, m, nb = self._cols, len(out), len(BODY_NAMES)
        return (out[:, c["xpos"]].reshape(m, nb, 3), out[:, c["xquat"]].reshape(m, nb, 4), out[:, c["ang"]],
                out[:, c["obs"]])

    # --- resets and read-out ----------------------------------------------------
    def _reset_envs(self, env_ids, qpos, qvel, object_qpos, object_qvel) -> None:
        q0, v0 = self._qpos_at, self._qvel_at
        ids = _numpy(env_ids)
        rows = np.repeat(self._template[None], len(ids), axis=0)
        rows[:, q0 : q0 + QPOS_SIZE] = _numpy(qpos)
        rows[:, v0 : v0 + QPOS_SIZE - 1] = _numpy(qvel)
        if object_qpos is None:  # the blocks' template quaternions are unit already
            root = rows[:, q0 + 3 : q0 + 7]
            root /= np.sqrt(np.einsum("mj,mj->m", root, root))[:, None]
        else:
            rows[:, self._obj_q_cols] = _numpy(object_qpos).reshape(len(ids), -1)
            quats = rows[:, self._quat_cols]  # (M, 1 + K, 4) unit quaternions for the root and the blocks
            rows[:, self._quat_cols] = quats / np.sqrt(np.einsum("mkj,mkj->mk", quats, quats))[..., None]
        if object_qvel is not None:
            rows[:, self._obj_v_cols] = _numpy(object_qvel).reshape(len(ids), -1)
        self._state[ids] = rows
        self._unstable[ids] = False
        self._readout[ids] = self._reset_readout(rows)

    def _reset_readout(self, rows: np.ndarray) -> np.ndarray:
        """The read-out rows of reset states `rows` (M, nstate). A state reset to before (the
        standing start, most often) takes its read-out from a small least-recently-used cache,
        keyed by the state's bytes: the read-out is a function of the state alone."""
        keys = [row.tobytes() for row in rows]
        block = np.empty((len(rows), self._readout.shape[1]), dtype=self._readout.dtype)
        miss = []
        for i, key in enumerate(keys):
            cached = self._reset_cache.pop(key, None)
            if cached is None:
                miss.append(i)
            else:
                block[i] = self._reset_cache[key] = cached  # back in as the newest: least recently used go first
        if miss:
            fresh = np.empty((len(miss), block.shape[1]), dtype=block.dtype)
            self._fill_readout(rows[miss], fresh, self._readout_views(fresh), self._reset_kinematics)
            block[miss] = fresh
            for i, row in zip(miss, fresh):
                self._reset_cache[keys[i]] = row
        return block

    def _read_state(self) -> SimState:
        # One private copy of the read-out; every field is a numpy view of it wrapped by
        # torch.from_numpy: right after the physics, torch's own slicing and arithmetic
        # run with cold caches at several times their usual cost (benchmarks/README.md).
        buf = self._readout.copy()
        c, n, nb, k = self._cols, self.num_envs, len(BODY_NAMES), self.num_objects
        qpos, qvel = buf[:, c["qpos"]], buf[:, c["qvel"]]
        if k:
            object_qpos, object_qvel = qpos[:, self._obj_qpos_idx], qvel[:, self._obj_qvel_idx]  # (N,K,7), (N,K,6)
            objects = (object_qpos[..., 0:3], object_qpos[..., 3:7], object_qvel[..., 0:3],
                       buf[:, c["obj_ang"]].reshape(n, k, 3))
        else:
            objects = self._no_objects
        f = torch.from_numpy
        return SimState(
            root_pos=f(qpos[:, 0:3]),
            root_quat=f(qpos[:, 3:7]),
            root_lin_vel=f(qvel[:, 0:3]),
            # MuJoCo's free-joint angular velocity is in the body frame; this is the world's
            root_ang_vel=f(buf[:, c["ang"]]),
            dof_pos=f(qpos[:, 7:QPOS_SIZE]),
            dof_vel=f(qvel[:, 6 : QPOS_SIZE - 1]),
            body_pos=f(buf[:, c["xpos"]].reshape(n, nb, 3)),
            body_quat=f(buf[:, c["xquat"]].reshape(n, nb, 4)),
            body_contact=f(buf[:, c["contact"]] > 0.5),
            object_pos=f(objects[0]),
            object_quat=f(objects[1]),
            object_lin_vel=f(objects[2]),
            object_ang_vel=f(objects[3]),
            character_obs=f(buf[:, c["obs"]]),
            unstable=f(self._unstable.copy()),
        )

    def save_physics_state(self) -> np.ndarray:
        return self._state.copy()

    def restore_physics_state(self, saved: np.ndarray, read_out: bool = True) -> None:
        self._state[:] = saved
        self._unstable[:] = False
        if read_out:  # body poses, features and contact flags of the restored states
            self._fill_readout(self._state, self._readout, self._readout_block_views, self._reset_kinematics)

    def full_qpos(self, env: int) -> np.ndarray:
        """The complete MuJoCo qpos of one environment (character and objects), for rendering."""
        return self._state[env, self._qpos_at : self._qpos_at + self.model.nq].copy()

    def close(self) -> None:
        self._pool.close()
        for r in self._rollouts:
            r.close()


def _numpy(t: Tensor) -> np.ndarray:
    """A CPU tensor's numpy view without going through torch's dispatcher when it can."""
    if t.requires_grad or t.device.type != "cpu":
        t = t.detach().cpu()
    return t.numpy()

