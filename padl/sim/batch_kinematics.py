"""Kinematics of many characters in one MuJoCo call, plus heading-frame features.

The model holds `copies` characters, each the character itself (free root and
hinges, so a copy's qpos is the character's qpos verbatim) with sites at the
key points, and after them one "heading" body per copy: three slides and a
hinge about z, set to the copy's pelvis position and heading angle (the root's
x axis on the floor). One `mj_kinematics` + `mj_sensorPos` then gives every
body's world pose and, through frame sensors, most of the observation in its
final frame: the root's axes and the key points relative to the heading body
(the heading frame of `padl.character.observation`), and each joint's axes in its
parent body's frame; a few numpy copies lay them out as the character
observation (`padl.character.observation`), and only the root's velocities are
rotated in numpy. Few numpy operations matter here: this runs right after the
physics, when every interpreter call costs several times its usual time.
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


def build_batch_kinematics_model(copies: int, contacts: bool = False) -> mujoco.MjModel:
    """`copies` characters and their heading bodies; with `contacts`, also the floor and
    each copy's floor-contact sensors (as the character's own), the copies colliding
    with the floor only."""
    xml = mjcf_path().read_text()
    spec = mujoco.MjSpec.from_string(xml)  # keeps the character's options, so attaching is silent
    contact_sensors = [s for s in spec.sensors if s.type == mujoco.mjtSensor.mjSENS_CONTACT]
    floor = spec.geom("floor")
    # pairs (a, floor) collide iff (a.contype & floor.conaffinity) or (floor.contype & a.conaffinity)
    touches_floor = {g.name: bool((g.contype & floor.conaffinity) or (floor.contype & g.conaffinity))
                     for g in spec.geoms if g.name != "floor"}
    for element in list(spec.actuators) + list(spec.sensors):
        spec.delete(element)
    spec.delete(spec.body("pelvis"))
    floor.contype, floor.conaffinity = 1, 0
    parents = _parents()
    xbody, site = mujoco.mjtObj.mjOBJ_XBODY, mujoco.mjtObj.mjOBJ_SITE
    for i in range(copies):
        p = f"env{i}/"
        child = mujoco.MjSpec.from_string(xml)
        for element in list(child.actuators) + list(child.sensors):
            child.delete(element)
        for k, (body, offset) in enumerate(KEY_POINTS):
            child.body(body).add_site(name=f"key{k}", pos=list(offset))
        if contacts:
            for g in child.geoms:  # never each other, the floor as in the character's model
                g.contype, g.conaffinity = 0, int(touches_floor.get(g.name, False))
        else:  # poses only: no geoms to place (mj_kinematics' share of them is about a fifth)
            for g in list(child.geoms):
                child.delete(g)
            for b in child.bodies:
                if b.name != "world":
                    b.explicitinertial, b.mass, b.inertia = True, 1.0, [1.0, 1.0, 1.0]
        spec.worldbody.add_frame().attach_body(child.body("pelvis"), p, "")

        def frame_axes(obj: str, ref: str) -> None:
            for sensor in (mujoco.mjtSensor.mjSENS_FRAMEXAXIS, mujoco.mjtSensor.mjSENS_FRAMEZAXIS):
                spec.add_sensor(type=sensor, objtype=xbody, objname=p + obj, reftype=xbody, refname=ref)

        frame_axes("pelvis", _heading_name(i))
        for _, body, _ in JOINT_GROUPS:
            frame_axes(body, p + parents[body])
        for k in range(_NK):
            spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=site, objname=f"{p}key{k}",
                            reftype=xbody, refname=_heading_name(i))
    for i in range(copies):  # after every character, so the copies' bodies and qpos stay contiguous
        heading = spec.worldbody.add_body(name=_heading_name(i), mass=1.0, inertia=[1.0, 1.0, 1.0],
                                          explicitinertial=True)
        free = mujoco.mjtLimited.mjLIMITED_FALSE
        for axis in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
            heading.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis), limited=free)
        heading.add_joint(type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], limited=free)
    if contacts:  # after every frame sensor: (copies, bodies) contact flags
        for i in range(copies):
            for c in contact_sensors:
                spec.add_sensor(type=c.type, objtype=c.objtype, objname=f"env{i}/{c.objname}", reftype=c.reftype,
                                refname=c.refname, intprm=list(c.intprm), dim=c.dim)
    return spec.compile()


def _heading_name(i: int) -> str:
    return f"env{i}/heading"


# root quaternion (w, x, y, z) -> its x axis' world x and y (times |q|^2): q^T A_k q
_HEADING_FORMS = np.zeros((2, 4, 4))
_HEADING_FORMS[0] = np.diag([1.0, 1.0, -1.0, -1.0])  # w^2 + x^2 - y^2 - z^2
_HEADING_FORMS[1, 1, 2] = _HEADING_FORMS[1, 2, 1] = _HEADING_FORMS[1, 0, 3] = _HEADING_FORMS[1, 3, 0] = 1.0  # 2(xy + wz)


class BatchKinematics:
    """Body poses and character observations (with `contacts`: floor-contact flags too)
    for up to `copies` characters per C call."""

    def __init__(self, copies: int, contacts: bool = False):
        self.copies = copies
        self.model = m = build_batch_kinematics_model(copies, contacts)
        nc = copies * QPOS_SIZE
        heading_ids = [m.body(_heading_name(i)).id for i in range(copies)]
        if m.nq != nc + 4 * copies or heading_ids != list(range(1 + copies * _NB, 1 + copies * (_NB + 1))):
            raise RuntimeError("unexpected kinematics model layout")
        self.data = mujoco.MjData(self.model)
        self.contacts = contacts
        self._nsens = ns = m.nsensordata // copies - (_NB if contacts else 0)  # 6 + 6 J + 3 K per copy
        self._contact_flags = self.data.sensordata[copies * ns :].reshape(copies, -1)
        if self._contact_flags.shape[1] != (_NB if contacts else 0):
            raise RuntimeError("unexpected kinematics sensor layout")
        self.obs_size = 1 + ns + 6 + QPOS_SIZE - 7  # + root height, root velocities, hinge velocities
        self._keys_at = ns - 3 * _NK  # where the key points start among a copy's sensors
        self._char_qpos = self.data.qpos[:nc].reshape(copies, QPOS_SIZE)
        self._heading_qpos = self.data.qpos[nc:].reshape(copies, 4)  # pelvis x, y, z; heading angle
        self._root_xmat = self.data.xmat[1 : 1 + copies * _NB : _NB].reshape(copies, 3, 3)
        self._heading_xmat = self.data.xmat[1 + copies * _NB :].reshape(copies, 3, 3)

    def compute(self, qpos: np.ndarray, qvel: np.ndarray, out: tuple[np.ndarray, ...] | None = None,
                contacts: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Character states qpos (N,38), qvel (N,37) -> body_pos (N,17,3), body_quat (N,17,4),
        world-frame root angular velocity (N,3), and the character observation (N,140) of
        `padl.character.observation.compute_character_observation` (where the root's x axis is
        vertical, the heading is taken as world x). `out`: arrays of those shapes to fill
        (any float dtype) instead of new ones. `contacts` (N,17), with a model built with
        contacts: filled with each body's floor-contact flag (the character model's contact
        sensors) at that state."""
        if contacts is not None and not self.contacts:
            raise ValueError("this kinematics model has no contact sensors")
        n = len(qpos)
        if out is None:
            out = (np.empty((n, _NB, 3)), np.empty((n, _NB, 4)), np.empty((n, 3)), np.empty((n, self.obs_size)))
        for start in range(0, n, self.copies):
            stop = min(start + self.copies, n)
            self._batch(qpos[start:stop], qvel[start:stop], *(o[start:stop] for o in out))
            if contacts is not None:
                contacts[start:stop] = self._contact_flags[: stop - start] > 0
        return out

    def _batch(self, q: np.ndarray, v: np.ndarray, pos: np.ndarray, quat: np.ndarray, ang: np.ndarray,
               obs: np.ndarray) -> None:
        m, d, k, keys = self.model, self.data, len(q), self._keys_at
        self._char_qpos[:k] = q
        heading = self._heading_qpos[:k]
        heading[:, :3] = q[:, :3]
        xy = np.einsum("ni,kij,nj->nk", q[:, 3:7], _HEADING_FORMS, q[:, 3:7])
        heading[:, 3] = np.arctan2(xy[:, 1], xy[:, 0])
        mujoco.mj_kinematics(m, d)
        if self.contacts:
            mujoco.mj_collision(m, d)
        mujoco.mj_sensorPos(m, d)
        bodies = slice(1, 1 + k * _NB)
        pos[:] = d.xpos[bodies].reshape(k, _NB, 3)
        quat[:] = d.xquat[bodies].reshape(k, _NB, 4)
        ang[:] = np.einsum("nij,nj->ni", self._root_xmat[:k], v[:, 3:6])
        # root velocities (world) into the heading frame: R_heading^T v
        vel = np.einsum("nji,nkj->nki", self._heading_xmat[:k], np.stack((v[:, :3], ang), axis=1))
        sens = d.sensordata[: k * self._nsens].reshape(k, self._nsens)
        # [root height | root axes | root velocities | joint axes | hinge velocities | key points]
        obs[:, 0] = q[:, 2]
        obs[:, 1:7] = sens[:, :6]
        obs[:, 7:13] = vel.reshape(k, 6)
        hinges = 7 + keys
        obs[:, 13:hinges] = sens[:, 6:keys]
        obs[:, hinges : hinges + QPOS_SIZE - 7] = v[:, 6:]
        obs[:, hinges + QPOS_SIZE - 7 :] = sens[:, keys:]
