"""Kinematics of many characters in one MuJoCo call, plus heading-frame features.

The model holds `copies` characters, each the character itself (free root and
hinges, so a copy's qpos is the character's qpos verbatim) with sites at the
key points and frame sensors: the root's three axes in the world, each joint's
axes in its parent body's frame, and the key points' offsets from the pelvis
in world axes (from one body per copy, after the characters, that only moves:
three slides, set to the pelvis position). A read-out has two
halves. `BatchKinematics.stage` runs one `mj_kinematics` + `mj_sensorPos` per
batch of copies (C calls that let the interpreter lock go) and copies out the
body poses and the sensors, a few numpy copies per batch. `heading_observation`
then turns the staged sensors of any number of characters at once into the
character observation (`padl.character.observation`): the heading angle, the
rotation into the heading frame and the layout, numpy operations over whole
columns. A simulator stages its chunks of environments on its threads and
finishes all of them in one call: few numpy operations per chunk matter,
because they hold the interpreter lock, right after the physics, when every
interpreter call costs several times its usual time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from padl.character.layout import BODY_NAMES, JOINT_GROUPS, KEY_POINTS, QPOS_SIZE, mjcf_path

_NB = len(BODY_NAMES)
_NK = len(KEY_POINTS)
_NJ = len(JOINT_GROUPS)
_AXES = (mujoco.mjtSensor.mjSENS_FRAMEXAXIS, mujoco.mjtSensor.mjSENS_FRAMEYAXIS, mujoco.mjtSensor.mjSENS_FRAMEZAXIS)
STAGED_SIZE = 9 + 6 * _NJ + 3 * _NK  # a character's staged sensors
OBS_SIZE = 1 + 12 + 6 * _NJ + (QPOS_SIZE - 7) + 3 * _NK  # the character observation


def _parents() -> dict[str, str]:
    spec = mujoco.MjSpec.from_file(str(mjcf_path()))
    return {b: spec.body(b).parent.name for b in BODY_NAMES[1:]}


def build_batch_kinematics_model(copies: int, contacts: bool = False) -> mujoco.MjModel:
    """`copies` characters and their sensors; with `contacts`, also the floor and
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
        # a copy's staged sensors: the root's axes (world), the joints' axes (parent), the key points
        # relative to the pelvis (world axes: from a body that only moves, set to the pelvis position)
        for sensor in _AXES:
            spec.add_sensor(type=sensor, objtype=xbody, objname=p + "pelvis")
        for _, body, _ in JOINT_GROUPS:
            for sensor in (_AXES[0], _AXES[2]):
                spec.add_sensor(type=sensor, objtype=xbody, objname=p + body, reftype=xbody,
                                refname=p + parents[body])
        for k in range(_NK):
            spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=site, objname=f"{p}key{k}",
                            reftype=xbody, refname=_origin_name(i))
    for i in range(copies):  # after every character, so the copies' bodies and qpos stay contiguous
        origin = spec.worldbody.add_body(name=_origin_name(i), mass=1.0, inertia=[1.0, 1.0, 1.0],
                                         explicitinertial=True)
        for axis in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
            origin.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis), limited=mujoco.mjtLimited.mjLIMITED_FALSE)
    if contacts:  # after every frame sensor: (copies, bodies) contact flags
        for i in range(copies):
            for c in contact_sensors:
                spec.add_sensor(type=c.type, objtype=c.objtype, objname=f"env{i}/{c.objname}", reftype=c.reftype,
                                refname=c.refname, intprm=list(c.intprm), dim=c.dim)
    return spec.compile()


def _origin_name(i: int) -> str:
    return f"env{i}/origin"


class BatchKinematics:
    """Body poses and character observations (with `contacts`: floor-contact flags too)
    for up to `copies` characters per C call."""

    def __init__(self, copies: int, contacts: bool = False):
        self.copies = copies
        self.model = m = build_batch_kinematics_model(copies, contacts)
        nc = copies * QPOS_SIZE
        origin_ids = [m.body(_origin_name(i)).id for i in range(copies)]
        if m.nq != nc + 3 * copies or origin_ids != list(range(1 + copies * _NB, 1 + copies * (_NB + 1))):
            raise RuntimeError("unexpected kinematics model layout")
        self.data = mujoco.MjData(self.model)
        self.contacts = contacts
        self.obs_size = OBS_SIZE
        self._sensors = self.data.sensordata[: copies * STAGED_SIZE].reshape(copies, STAGED_SIZE)
        self._contact_flags = self.data.sensordata[copies * STAGED_SIZE :].reshape(copies, -1)
        if self._contact_flags.shape[1] != (_NB if contacts else 0):
            raise RuntimeError("unexpected kinematics sensor layout")
        self._char_qpos = self.data.qpos[:nc].reshape(copies, QPOS_SIZE)
        self._origin_qpos = self.data.qpos[nc:].reshape(copies, 3)  # the pelvis position
        self._xpos = self.data.xpos[1 : 1 + copies * _NB].reshape(copies, _NB, 3)
        self._xquat = self.data.xquat[1 : 1 + copies * _NB].reshape(copies, _NB, 4)

    def compute(self, qpos: np.ndarray, qvel: np.ndarray, out: tuple[np.ndarray, ...] | None = None,
                contacts: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Character states qpos (N,38), qvel (N,37) -> body_pos (N,17,3), body_quat (N,17,4),
        world-frame root angular velocity (N,3), and the character observation (N,140) of
        `padl.character.observation.compute_character_observation` (where the root's x axis is
        vertical, the heading is taken as world x). `out`: arrays of those shapes to fill
        (any float dtype) instead of new ones. `contacts` (N,17), with a model built with
        contacts: filled with each body's floor-contact flag (the character model's contact
        sensors) at that state."""
        n = len(qpos)
        if out is None:
            out = (np.empty((n, _NB, 3)), np.empty((n, _NB, 4)), np.empty((n, 3)), np.empty((n, OBS_SIZE)))
        staged = np.empty((n, STAGED_SIZE))
        self.stage(qpos, out[0], out[1], staged, contacts)
        heading_observation(qpos, qvel, staged, out[2], out[3])
        return out

    def stage(self, qpos: np.ndarray, pos: np.ndarray, quat: np.ndarray, staged: np.ndarray,
              contacts: np.ndarray | None = None) -> None:
        """The first half of `compute` for qpos (N,38): fills body_pos (N,17,3), body_quat
        (N,17,4), the staged sensors (N, STAGED_SIZE) that `heading_observation` finishes,
        and, if given, the contact flags (N,17)."""
        if contacts is not None and not self.contacts:
            raise ValueError("this kinematics model has no contact sensors")
        m, d = self.model, self.data
        for start in range(0, len(qpos), self.copies):
            stop = min(start + self.copies, len(qpos))
            k = stop - start
            self._char_qpos[:k] = qpos[start:stop]
            self._origin_qpos[:k] = qpos[start:stop, :3]
            mujoco.mj_kinematics(m, d)
            if self.contacts:
                mujoco.mj_collision(m, d)
            mujoco.mj_sensorPos(m, d)
            pos[start:stop] = self._xpos[:k]
            quat[start:stop] = self._xquat[:k]
            staged[start:stop] = self._sensors[:k]
            if contacts is not None:
                contacts[start:stop] = self._contact_flags[:k] > 0


def heading_observation(qpos: np.ndarray, qvel: np.ndarray, staged: np.ndarray, ang: np.ndarray,
                        obs: np.ndarray) -> None:
    """The second half of `BatchKinematics.compute`, for any number N of characters at once:
    qpos (N,38), qvel (N,37) and their staged sensors (N, STAGED_SIZE) -> fills the world-frame
    root angular velocity `ang` (N,3) and the character observation `obs` (N,140)."""
    n = len(qpos)
    axes = staged[:, :9].reshape(n, 3, 3)  # the root's x, y and z axes in the world
    heading = np.arctan2(axes[:, 0, 1], axes[:, 0, 0])[:, None]
    cos, sin = np.cos(heading), np.sin(heading)
    ang_world = np.einsum("nkj,nk->nj", axes, qvel[:, 3:6])  # the root's body-frame angular velocity, turned
    keys = staged[:, 9 + 6 * _NJ :].reshape(n, _NK, 3)  # relative to the pelvis
    # root tangent and normal, root linear and angular velocity, key points: into the heading frame
    vectors = np.concatenate((axes[:, 0:1], axes[:, 2:3], qvel[:, None, :3], ang_world[:, None], keys), axis=1)
    local = np.empty_like(vectors)
    x, y = vectors[..., 0], vectors[..., 1]
    local[..., 0] = cos * x + sin * y
    local[..., 1] = cos * y - sin * x
    local[..., 2] = vectors[..., 2]
    # [root height | root axes | root velocities | joint axes | hinge velocities | key points]
    hinges = 13 + 6 * _NJ
    obs[:, 0] = qpos[:, 2]
    obs[:, 1:13] = local[:, :4].reshape(n, 12)
    obs[:, 13:hinges] = staged[:, 9 : 9 + 6 * _NJ]
    obs[:, hinges : hinges + QPOS_SIZE - 7] = qvel[:, 6:]
    obs[:, hinges + QPOS_SIZE - 7 :] = local[:, 4:].reshape(n, 3 * _NK)
    ang[:] = ang_world
