"""Kinematics of many characters in one MuJoCo call, plus heading-frame features.

The model holds `copies` characters, each the character itself (free root and
hinges, so a copy's qpos is the character's qpos verbatim) with sites at the
key points. One `mj_kinematics` + `mj_sensorPos` gives every body's world pose
and, through frame sensors, the pieces of the observation: the root's axes and
the key points in world axes, and each joint's axes in its parent body's frame
(heading-independent). A few numpy operations then rotate the world vectors
into the heading frame (see `padl.env.observations`). Few numpy operations
matter here: this runs right after the physics, when every interpreter call
costs several times its usual time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from padl.character.layout import BODY_NAMES, JOINT_GROUPS, KEY_POINTS, QPOS_SIZE, mjcf_path

_NB = len(BODY_NAMES)
_NK = len(KEY_POINTS)


def _parents() -> dict[str, str]:
    spec = mujoco.MjSpec.from_file(str(mjcf_path()))
    return {b: spec.body(b).parent.name for b in BODY_NAMES[1:]}


def build_batch_kinematics_model(copies: int) -> mujoco.MjModel:
    xml = mjcf_path().read_text()
    spec = mujoco.MjSpec.from_string(xml)  # keeps the character's options, so attaching is silent
    for element in list(spec.actuators) + list(spec.sensors):
        spec.delete(element)
    spec.delete(spec.body("pelvis"))
    parents = _parents()
    xbody, site = mujoco.mjtObj.mjOBJ_XBODY, mujoco.mjtObj.mjOBJ_SITE
    for i in range(copies):
        p = f"env{i}/"
        child = mujoco.MjSpec.from_string(xml)
        for element in list(child.actuators) + list(child.sensors):
            child.delete(element)
        for k, (body, offset) in enumerate(KEY_POINTS):
            child.body(body).add_site(name=f"key{k}", pos=list(offset))
        spec.worldbody.add_frame().attach_body(child.body("pelvis"), p, "")

        def frame_axes(obj: str, ref: str | None) -> None:
            for sensor in (mujoco.mjtSensor.mjSENS_FRAMEXAXIS, mujoco.mjtSensor.mjSENS_FRAMEZAXIS):
                if ref is None:
                    spec.add_sensor(type=sensor, objtype=xbody, objname=p + obj)
                else:
                    spec.add_sensor(type=sensor, objtype=xbody, objname=p + obj, reftype=xbody, refname=p + ref)

        frame_axes("pelvis", None)  # world axes
        for _, body, _ in JOINT_GROUPS:
            frame_axes(body, parents[body])
        for k in range(_NK):  # world positions
            spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=site, objname=f"{p}key{k}")
    return spec.compile()


class BatchKinematics:
    """Body poses and heading-frame features for up to `copies` characters per C call."""

    def __init__(self, copies: int):
        self.copies = copies
        self.model = build_batch_kinematics_model(copies)
        if self.model.nq != copies * QPOS_SIZE:
            raise RuntimeError("unexpected kinematics model layout")
        self.data = mujoco.MjData(self.model)
        self._nsens = self.model.nsensordata // copies  # 6 + 6 J + 3 K per copy
        self.num_features = self._nsens + 6  # + root linear and angular velocity
        self._joints = slice(6, self._nsens - 3 * _NK)

    def compute(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Character states qpos (N,38), qvel (N,37) -> body_pos (N,17,3), body_quat (N,17,4),
        world-frame root angular velocity (N,3), and features (N, 12 + 6 J + 3 K): root tangent/normal,
        root linear and angular velocity, joint tangents/normals, key points, all in the
        heading frame (`padl.env.observations.compute_heading_features`)."""
        n = len(qpos)
        pos, quat = np.empty((n, _NB, 3)), np.empty((n, _NB, 4))
        ang_world, feats = np.empty((n, 3)), np.empty((n, self.num_features))
        m, d, b, ns = self.model, self.data, self.copies, self._nsens
        joints = self._joints
        for start in range(0, n, b):
            stop = min(start + b, n)
            k = stop - start
            q, v = qpos[start:stop], qvel[start:stop]
            d.qpos[: k * QPOS_SIZE] = q.reshape(-1)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_sensorPos(m, d)
            bodies = slice(1, 1 + k * _NB)
            pos[start:stop] = d.xpos[bodies].reshape(k, _NB, 3)
            quat[start:stop] = d.xquat[bodies].reshape(k, _NB, 4)
            sens = d.sensordata[: k * ns].reshape(k, ns)
            ang = ang_world[start:stop] = np.einsum("nij,nj->ni", d.xmat[1 : 1 + k * _NB : _NB].reshape(k, 3, 3), v[:, 3:6])
            # world vectors: root x and z axes, linear and angular velocity, key points from the pelvis
            world = np.concatenate((sens[:, :6], v[:, :3], ang, sens[:, joints.stop :]), axis=1).reshape(k, -1, 3)
            world[:, 4:] -= q[:, None, 0:3]
            # heading = the root x axis on the floor; rotate the vectors by -heading about z
            fx, fy = world[:, 0:1, 0], world[:, 0:1, 1]
            inv = 1.0 / np.sqrt(np.maximum(fx * fx + fy * fy, 1e-24))
            c, s = fx * inv, fy * inv
            local = np.stack((c * world[..., 0] + s * world[..., 1], c * world[..., 1] - s * world[..., 0],
                              world[..., 2]), axis=-1).reshape(k, -1)
            f = feats[start:stop]
            f[:, :12] = local[:, :12]
            f[:, 12 : 12 + joints.stop - joints.start] = sens[:, joints]
            f[:, 12 + joints.stop - joints.start :] = local[:, 12:]
        return pos, quat, ang_world, feats
