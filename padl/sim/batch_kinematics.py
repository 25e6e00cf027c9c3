"""Kinematics of many characters in one MuJoCo call, plus heading-frame features.

The model holds `copies` characters. In each copy the free root is replaced by a
*heading* body (slides x, y, z and a hinge about z: the character's position and
yaw) carrying the pelvis on a ball joint (the remaining tilt). One
`mj_kinematics` + `mj_sensorPos` then gives every body's world pose and, through
frame sensors measured relative to the heading body or a joint's parent body,
the heading-frame parts of the observation (see `padl.env.observations`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from padl.character.layout import BODY_NAMES, JOINT_GROUPS, KEY_POINTS, QPOS_SIZE, mjcf_path

_NB = len(BODY_NAMES)
_KIN_QPOS = QPOS_SIZE + 1  # x, y, z, yaw, tilt quaternion, hinges
_UNLIMITED = mujoco.mjtLimited.mjLIMITED_FALSE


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
        heading = spec.worldbody.add_body(name=p + "heading")
        for kind, axis in ((mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]), (mujoco.mjtJoint.mjJNT_SLIDE, [0, 1, 0]),
                           (mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1]), (mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1])):
            heading.add_joint(type=kind, axis=axis, limited=_UNLIMITED)
        heading.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01], contype=0, conaffinity=0, mass=0.01)
        child = mujoco.MjSpec.from_string(xml)
        for element in list(child.actuators) + list(child.sensors):
            child.delete(element)
        pelvis = child.body("pelvis")
        pelvis.pos = [0, 0, 0]
        child.delete(child.joint("root"))
        pelvis.add_joint(type=mujoco.mjtJoint.mjJNT_BALL, name="tilt", limited=_UNLIMITED)
        for k, (body, offset) in enumerate(KEY_POINTS):
            child.body(body).add_site(name=f"key{k}", pos=list(offset))
        heading.add_frame().attach_body(pelvis, p, "")

        def frame_axes(obj: str, ref: str) -> None:
            for sensor in (mujoco.mjtSensor.mjSENS_FRAMEXAXIS, mujoco.mjtSensor.mjSENS_FRAMEZAXIS):
                spec.add_sensor(type=sensor, objtype=xbody, objname=p + obj, reftype=xbody, refname=p + ref)

        frame_axes("pelvis", "heading")
        for _, body, _ in JOINT_GROUPS:
            frame_axes(body, parents[body])
        for k in range(len(KEY_POINTS)):
            spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=site, objname=f"{p}key{k}",
                            reftype=xbody, refname=p + "heading")
    return spec.compile()


def heading_and_tilt(qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split root quaternions (N,4) into yaw angles (N,) and tilt quaternions (N,4)
    with root = Rz(yaw) * tilt."""
    w, x, y, z = np.ascontiguousarray(qpos.T)
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    c, s = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    tilt = np.stack((c * w + s * z, c * x + s * y, c * y - s * x, c * z - s * w), axis=1)
    return yaw, tilt


class BatchKinematics:
    """Body poses and heading-frame features for up to `copies` characters per C call."""

    def __init__(self, copies: int):
        self.copies = copies
        self.model = build_batch_kinematics_model(copies)
        self.data = mujoco.MjData(self.model)
        self.num_features = self.model.nsensordata // copies + 6
        self._stride = _NB + 1  # per copy: heading body + 17 character bodies

    def compute(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Character states qpos (N,38), qvel (N,37) -> body_pos (N,17,3), body_quat (N,17,4),
        world-frame root angular velocity (N,3), and features (N, 12 + 6 J + 3 K): root tangent/normal,
        root linear and angular velocity, joint tangents/normals, key points, all in the
        heading frame (`padl.env.observations.compute_heading_features`)."""
        n = len(qpos)
        pos, quat = np.empty((n, _NB, 3)), np.empty((n, _NB, 4))
        ang_world, feats = np.empty((n, 3)), np.empty((n, self.num_features))
        m, d, b = self.model, self.data, self.copies
        nsens = self.num_features - 6
        for start in range(0, n, b):
            stop = min(start + b, n)
            k = stop - start
            q = qpos[start:stop]
            yaw, tilt = heading_and_tilt(q[:, 3:7])
            kq = d.qpos[: k * _KIN_QPOS].reshape(k, _KIN_QPOS)
            kq[:, 0:3] = q[:, 0:3]
            kq[:, 3] = yaw
            kq[:, 4:8] = tilt
            kq[:, 8:] = q[:, 7:]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_sensorPos(m, d)
            bodies = slice(1, 1 + k * self._stride)
            pos[start:stop] = d.xpos[bodies].reshape(k, self._stride, 3)[:, 1:]
            quat[start:stop] = d.xquat[bodies].reshape(k, self._stride, 4)[:, 1:]
            r = d.xmat[bodies].reshape(k, self._stride, 3, 3)[:, 1]
            sens = d.sensordata[: k * nsens].reshape(k, nsens)
            v = qvel[start:stop]
            c, s = np.cos(yaw), np.sin(yaw)
            ang = ang_world[start:stop] = np.einsum("nij,nj->ni", r, v[:, 3:6])  # body frame -> world
            f = feats[start:stop]
            f[:, 0:6] = sens[:, 0:6]
            for col, vec in ((6, v[:, 0:3]), (9, ang)):  # world -> heading frame: rotate by -yaw
                f[:, col] = c * vec[:, 0] + s * vec[:, 1]
                f[:, col + 1] = -s * vec[:, 0] + c * vec[:, 1]
                f[:, col + 2] = vec[:, 2]
            f[:, 12:] = sens[:, 6:]
        return pos, quat, ang_world, feats
