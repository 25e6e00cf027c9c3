"""Small motion files the tests write themselves, in padl, DeepMimic and ASE formats."""

from __future__ import annotations

import collections
import json
from pathlib import Path

import numpy as np
import torch

from padl.character.layout import BODY_NAMES, JOINT_GROUPS, default_layout, load_character_model
from padl.character.rotations import xyz_hinges_to_quat, y_hinge_to_quat


def smooth_motion(rng: np.random.Generator, frames: int = 40, fps: float = 30.0) -> np.ndarray:
    """A smooth random padl motion inside the joint limits (T, 38), walking along +x."""
    layout = default_layout()
    low, high = layout.dof_low, layout.dof_high
    t = np.arange(frames) / fps
    mid = 0.5 * (low + high)
    amp = 0.35 * (high - low)
    phase = rng.uniform(0, 2 * np.pi, size=31)
    freq = rng.uniform(0.3, 1.2, size=31)
    q = np.zeros((frames, 38))
    q[:, 7:] = np.clip(mid + amp * np.sin(2 * np.pi * freq * t[:, None] + phase), low + 1e-3, high - 1e-3)
    q[:, 0] = 1.2 * t
    q[:, 1] = 0.1 * np.sin(t)
    q[:, 2] = 0.9 + 0.03 * np.sin(3 * t)
    yaw, pitch = 0.3 * np.sin(t), 0.1 * np.cos(2 * t)
    qy = np.stack((np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)), 1)
    qp = np.stack((np.cos(pitch / 2), 0 * t, np.sin(pitch / 2), 0 * t), 1)
    from padl.character.rotations import quat_mul

    q[:, 3:7] = quat_mul(torch.as_tensor(qy), torch.as_tensor(qp)).numpy()
    return q


def local_rotations(qpos: np.ndarray) -> dict[str, np.ndarray]:
    """Local joint rotations (T,4) w-x-y-z per joint group from padl hinges."""
    layout = default_layout()
    out = {}
    dof = torch.as_tensor(qpos[:, 7:])
    for name, start, size in layout.joint_dof_slices:
        out[name] = (xyz_hinges_to_quat(dof[:, start : start + 3]) if size == 3 else y_hinge_to_quat(dof[:, start])).numpy()
    return out


def write_deepmimic(path: Path, qpos: np.ndarray, fps: float = 30.0, loop: str = "wrap") -> None:
    """Inverse of the DeepMimic importer's conversion (padl (x, y, z) -> DeepMimic (x, z, -y))."""
    def vec(v):
        return np.stack((v[..., 0], v[..., 2], -v[..., 1]), -1)

    def quat(q):
        return np.stack((q[..., 0], q[..., 1], q[..., 3], -q[..., 2]), -1)

    local = local_rotations(qpos)
    knee = default_layout().hinge_names
    t = len(qpos)
    cols = [np.full((t, 1), 1.0 / fps), vec(qpos[:, :3]), quat(qpos[:, 3:7])]
    for joint in ("abdomen", "neck", "right_hip", "right_knee", "right_ankle", "right_shoulder", "right_elbow",
                  "left_hip", "left_knee", "left_ankle", "left_shoulder", "left_elbow"):
        if joint.endswith(("knee", "elbow")):
            cols.append(-qpos[:, 7 + knee.index(joint)][:, None])
        else:
            cols.append(quat(local[joint]))
    frames = np.concatenate(cols, axis=1)
    frames[-1, 0] = 0.0
    path.write_text(json.dumps({"Loop": loop, "Frames": frames.tolist()}))


def ase_dict(qpos: np.ndarray, fps: float = 30.0) -> collections.OrderedDict:
    """An ASE SkeletonMotion dictionary of a padl motion, built from padl's own skeleton."""
    m = load_character_model()
    local = local_rotations(qpos)
    t = len(qpos)
    rot = np.zeros((t, len(BODY_NAMES), 4))
    rot[..., 0] = 1.0
    rot[:, 0] = qpos[:, 3:7]
    for joint, body, _ in JOINT_GROUPS:
        rot[:, BODY_NAMES.index(body)] = local[joint]
    parents = [-1] + [BODY_NAMES.index(m.body(m.body_parentid[m.body(b).id]).name) for b in BODY_NAMES[1:]]
    offsets = np.array([m.body_pos[m.body(b).id] for b in BODY_NAMES])
    offsets[0] = 0
    arr = lambda a, dt: {"arr": a.astype(dt), "context": {"dtype": dt}}  # noqa: E731
    return collections.OrderedDict(
        rotation=arr(rot[..., [1, 2, 3, 0]], "float32"),
        root_translation=arr(qpos[:, :3], "float32"),
        global_velocity=arr(np.zeros((t, 17, 3)), "float32"),
        global_angular_velocity=arr(np.zeros((t, 17, 3)), "float32"),
        skeleton_tree=collections.OrderedDict(
            node_names=list(BODY_NAMES),
            parent_indices=arr(np.array(parents), "int64"),
            local_translation=arr(offsets, "float32"),
        ),
        is_local=True,
        fps=fps,
        __name__="SkeletonMotion",
    )


def write_ase(path: Path, qpos: np.ndarray, fps: float = 30.0, **overrides) -> None:
    d = ase_dict(qpos, fps)
    d.update(overrides)
    np.save(path, d, allow_pickle=True)
