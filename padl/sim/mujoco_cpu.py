"""C MuJoCo backend.

Physics: one persistent `mujoco.rollout.Rollout` pool steps every environment
`substeps` times per control step in C threads, reading and writing whole state
arrays, so no Python runs per environment or per substep.

Body poses: a kinematics-only model holding `batch` copies of the character
computes the poses of that many environments in one `mj_kinematics` call.

Contacts: the model's contact sensors, evaluated by MuJoCo at the start of the
last substep (for a freshly reset environment: at its reset state).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
import torch
from mujoco import rollout
from torch import Tensor

from padl.character.layout import BODY_NAMES, QPOS_SIZE, default_qpos, layout_from_model, mjcf_path
from padl.character.rotations import quat_rotate
from padl.sim.base import SimConfig, Simulator, SimState
from padl.sim.scene import SceneConfig, block_body_name, build_scene_model

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def build_kinematics_model(copies: int) -> mujoco.MjModel:
    """A model with `copies` independent copies of the character: its qpos is the
    copies' 38-number qpos one after another, and its bodies 1.. are the copies'
    17 bodies in padl order, copy by copy. Only used for kinematics."""
    xml = mjcf_path().read_text()
    spec = mujoco.MjSpec.from_string(xml)  # copy 0; same options, so attaching is silent
    for i in range(1, copies):
        child = mujoco.MjSpec.from_string(xml)
        spec.worldbody.add_frame().attach_body(child.body("pelvis"), f"env{i}/", "")
    return spec.compile()


class MujocoCpuSimulator(Simulator):
    def __init__(self, config: SimConfig, scene: SceneConfig | None = None, kinematics_batch: int = 128):
        scene = scene or SceneConfig()
        if config.num_envs < 1:
            raise ValueError("num_envs must be at least 1")
        if config.substeps < 1:
            raise ValueError("substeps must be at least 1")
        self.config = config
        self.model = m = build_scene_model(scene)
        self.layout = layout_from_model(m)
        ids = self.layout.body_ids
        if not np.array_equal(ids, np.arange(1, 1 + len(BODY_NAMES))):
            raise ValueError("character bodies must come first in the model, in padl order")
        self.num_envs = n = config.num_envs
        self.substeps = config.substeps
        self.control_dt = float(m.opt.timestep) * config.substeps
        self.object_names = tuple(b.colour for b in scene.blocks)
        self.num_objects = len(self.object_names)

        # state vector layout (time, qpos, qvel, ...), checked against MuJoCo
        self._nstate = mujoco.mj_stateSize(m, _STATE)
        self._qpos_at = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
        self._qvel_at = self._qpos_at + m.nq
        scratch = mujoco.MjData(m)
        self._scratch = scratch
        self._template = np.zeros(self._nstate)
        mujoco.mj_getState(m, scratch, self._template, _STATE)
        if not np.allclose(self._template[self._qpos_at : self._qpos_at + m.nq], m.qpos0):
            raise RuntimeError("unexpected MuJoCo state layout")

        self._obj_qadr = [int(m.jnt_qposadr[m.joint(block_body_name(c)).id]) for c in self.object_names]
        self._obj_vadr = [int(m.jnt_dofadr[m.joint(block_body_name(c)).id]) for c in self.object_names]
        self._contact_adr = np.array(
            [m.sensor_adr[m.sensor(f"contact_{b}").id] for b in BODY_NAMES], dtype=np.int64
        )

        threads = config.threads or os.cpu_count() or 1
        self.threads = max(1, min(threads, n))
        self._pool = rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)
        self._thread_datas = [mujoco.MjData(m) for _ in range(self.threads)]
        self._models = [m] * n

        self._state = np.repeat(self._template[None], n, axis=0)
        self._ctrl = np.zeros((n, self.substeps, m.nu))
        self._out_state = np.zeros((n, self.substeps, self._nstate))
        self._out_sensors = np.zeros((n, self.substeps, m.nsensordata))
        self._sensors = np.zeros((n, m.nsensordata))

        self._kin_batch = max(1, min(kinematics_batch, n))
        self._kin_model = build_kinematics_model(self._kin_batch)
        self._kin_data = mujoco.MjData(self._kin_model)
        nb = len(BODY_NAMES)
        self._xpos = np.zeros((n, nb, 3), dtype=np.float32)
        self._xquat = np.zeros((n, nb, 4), dtype=np.float32)

        standing = torch.as_tensor(default_qpos(), dtype=torch.float64).expand(n, QPOS_SIZE)
        self.reset(torch.arange(n), standing, torch.zeros(n, QPOS_SIZE - 1, dtype=torch.float64))

    # --- stepping -------------------------------------------------------------
    def _advance(self, pd_targets: Tensor) -> None:
        self._ctrl[:, :, : self.layout.num_dofs] = pd_targets.detach().cpu().numpy()[:, None, :]
        self._pool.rollout(
            self._models, self._thread_datas, self._state, self._ctrl,
            nstep=self.substeps, skip_checks=True, state=self._out_state, sensordata=self._out_sensors,
        )
        self._state[:] = self._out_state[:, -1]

    def _step(self, pd_targets: Tensor) -> None:
        self._advance(pd_targets)
        self._sensors[:] = self._out_sensors[:, -1]
        self._update_poses()

    def _step_physics_only(self, pd_targets: Tensor) -> None:
        self._advance(pd_targets)

    def _update_poses(self) -> None:
        """Body poses of every environment from its qpos, `kinematics_batch` per C call."""
        q0, nb, b = self._qpos_at, len(BODY_NAMES), self._kin_batch
        kd = self._kin_data
        for start in range(0, self.num_envs, b):
            stop = min(start + b, self.num_envs)
            k = stop - start
            kd.qpos[: k * QPOS_SIZE] = self._state[start:stop, q0 : q0 + QPOS_SIZE].ravel()
            mujoco.mj_kinematics(self._kin_model, kd)
            self._xpos[start:stop] = kd.xpos[1 : 1 + k * nb].reshape(k, nb, 3)
            self._xquat[start:stop] = kd.xquat[1 : 1 + k * nb].reshape(k, nb, 4)

    # --- resets and read-out ----------------------------------------------------
    def _reset_envs(self, env_ids, qpos, qvel, object_qpos, object_qvel) -> None:
        m, q0, v0 = self.model, self._qpos_at, self._qvel_at
        ids = env_ids.numpy()
        rows = np.repeat(self._template[None], len(ids), axis=0)
        rows[:, q0 : q0 + QPOS_SIZE] = qpos.detach().cpu().numpy()
        rows[:, v0 : v0 + QPOS_SIZE - 1] = qvel.detach().cpu().numpy()
        oq = None if object_qpos is None else object_qpos.detach().cpu().numpy()
        ov = None if object_qvel is None else object_qvel.detach().cpu().numpy()
        for k in range(self.num_objects):
            if oq is not None:
                rows[:, q0 + self._obj_qadr[k] : q0 + self._obj_qadr[k] + 7] = oq[:, k]
            if ov is not None:
                rows[:, v0 + self._obj_vadr[k] : v0 + self._obj_vadr[k] + 6] = ov[:, k]
        for adr in [0, *self._obj_qadr]:  # unit quaternions for the root and the blocks
            quat = rows[:, q0 + adr + 3 : q0 + adr + 7]
            quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        d, nb = self._scratch, len(BODY_NAMES)
        for row, i in zip(rows, ids):  # body poses and contact sensors at the reset state
            mujoco.mj_setState(m, d, row, _STATE)
            mujoco.mj_fwdPosition(m, d)
            mujoco.mj_sensorPos(m, d)  # contact sensors need only the position stage
            self._sensors[i] = d.sensordata
            self._xpos[i] = d.xpos[1 : 1 + nb]
            self._xquat[i] = d.xquat[1 : 1 + nb]
        self._state[ids] = rows

    def _read_state(self) -> SimState:
        q0, v0 = self._qpos_at, self._qvel_at
        state = torch.from_numpy(self._state).to(torch.float32)  # a private copy
        qpos = state[:, q0 : q0 + self.model.nq]
        qvel = state[:, v0 : v0 + self.model.nv]
        root_quat = qpos[:, 3:7]
        n, k = self.num_envs, self.num_objects
        if k:
            qadr = torch.tensor(self._obj_qadr)[:, None] + torch.arange(7)
            vadr = torch.tensor(self._obj_vadr)[:, None] + torch.arange(6)
            object_qpos, object_qvel = qpos[:, qadr], qvel[:, vadr]  # (N,K,7), (N,K,6)
            object_ang_vel = quat_rotate(object_qpos[..., 3:7], object_qvel[..., 3:6])
        else:
            object_qpos, object_qvel = qpos.new_zeros((n, 0, 7)), qvel.new_zeros((n, 0, 6))
            object_ang_vel = object_qvel[..., 3:6]
        return SimState(
            root_pos=qpos[:, 0:3],
            root_quat=root_quat,
            root_lin_vel=qvel[:, 0:3],
            # MuJoCo's free-joint angular velocity is in the body frame
            root_ang_vel=quat_rotate(root_quat, qvel[:, 3:6]),
            dof_pos=qpos[:, 7:QPOS_SIZE],
            dof_vel=qvel[:, 6 : QPOS_SIZE - 1],
            body_pos=torch.from_numpy(self._xpos.copy()),
            body_quat=torch.from_numpy(self._xquat.copy()),
            body_contact=torch.from_numpy(self._sensors[:, self._contact_adr] > 0),
            object_pos=object_qpos[..., 0:3],
            object_quat=object_qpos[..., 3:7],
            object_lin_vel=object_qvel[..., 0:3],
            object_ang_vel=object_ang_vel,
        )

    def save_physics_state(self) -> np.ndarray:
        return self._state.copy()

    def restore_physics_state(self, saved: np.ndarray) -> None:
        self._state[:] = saved

    def full_qpos(self, env: int) -> np.ndarray:
        """The complete MuJoCo qpos of one environment (character and objects), for rendering."""
        return self._state[env, self._qpos_at : self._qpos_at + self.model.nq].copy()

    def close(self) -> None:
        self._pool.close()
