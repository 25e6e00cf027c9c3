"""DeepMimic `humanoid3d` motion files -> padl clips.

Frames are 44 numbers: duration; root position (y up); root rotation; chest,
neck, right hip (quaternions w, x, y, z); right knee (angle); right ankle, right
shoulder; right elbow (angle); left hip; left knee; left ankle, left shoulder;
left elbow. DeepMimic's frame is x forward, y up, z to the character's right;
padl's is x forward, z up, y to the left: the change of basis is a +90 degree
turn about x, (x, y, z) -> (x, -z, y), applied to positions and to the vector
parts of quaternions. Revolute joints turn about DeepMimic's z, i.e. padl's -y.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from padl.errors import PadlError
from padl.motion.clip import Clip
from padl.motion.importers.common import check_qpos, ground, hinges_from_joint_rotations, resample_uniform

FRAME_SIZE = 44
# (padl joint, offset of its value in the frame, size): spherical joints 4, revolute 1
_LAYOUT = (
    ("abdomen", 8, 4), ("neck", 12, 4), ("right_hip", 16, 4), ("right_knee", 20, 1), ("right_ankle", 21, 4),
    ("right_shoulder", 25, 4), ("right_elbow", 29, 1), ("left_hip", 30, 4), ("left_knee", 34, 1),
    ("left_ankle", 35, 4), ("left_shoulder", 39, 4), ("left_elbow", 43, 1),
)


def clip_id_from_path(path: Path) -> str:
    name = path.stem
    return name[len("humanoid3d_"):] if name.startswith("humanoid3d_") else name


def to_padl_vectors(v: np.ndarray) -> np.ndarray:
    """(..., 3) DeepMimic -> padl: (x, y, z) -> (x, -z, y)."""
    return np.stack((v[..., 0], -v[..., 2], v[..., 1]), axis=-1)


def to_padl_quats(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (w, x, y, z) in DeepMimic's frame -> padl's frame."""
    return np.stack((q[..., 0], q[..., 1], -q[..., 3], q[..., 2]), axis=-1)


MAX_FILE_BYTES = 256 * 2**20  # an hour of frames at 120 Hz is ~100 MB of JSON


def read_frames(path: Path) -> tuple[np.ndarray, bool]:
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise PadlError(f"{path}: larger than {MAX_FILE_BYTES // 2**20} MB, more than any motion clip")
        raw = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PadlError(f"{path}: not a DeepMimic motion file ({exc})") from None
    except RecursionError:  # lists nested thousands deep
        raise PadlError(f"{path}: not a DeepMimic motion file (nested too deep)") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("Frames"), list):
        raise PadlError(f"{path}: needs a 'Frames' list")
    try:
        frames = np.asarray(raw["Frames"], dtype=np.float64)
    except (TypeError, ValueError):
        raise PadlError(f"{path}: every frame must be a list of {FRAME_SIZE} numbers") from None
    if frames.ndim != 2 or frames.shape[1] != FRAME_SIZE:
        raise PadlError(f"{path}: every frame must be a list of {FRAME_SIZE} numbers")
    if len(frames) < 2:
        raise PadlError(f"{path}: needs at least 2 frames")
    if not np.isfinite(frames).all():
        raise PadlError(f"{path}: frames contain NaN or inf")
    if (frames[:-1, 0] <= 0).any():
        raise PadlError(f"{path}: frame durations must be positive")
    for _, at, size in _LAYOUT + (("root", 4, 4),):
        if size == 4 and (np.linalg.norm(frames[:, at : at + 4], axis=1) < 1e-6).any():
            raise PadlError(f"{path}: a quaternion has zero length")
    return frames, raw.get("Loop") == "wrap"


def convert_frames(frames: np.ndarray) -> np.ndarray:
    """(T, 44) DeepMimic frames -> (T, 38) padl qpos (not yet resampled or grounded)."""
    t = len(frames)
    qpos = np.zeros((t, 38))
    qpos[:, 0:3] = to_padl_vectors(frames[:, 1:4])
    root = to_padl_quats(frames[:, 4:8])
    qpos[:, 3:7] = root / np.linalg.norm(root, axis=1, keepdims=True)
    local = {}
    for joint, at, size in _LAYOUT:
        if size == 4:
            local[joint] = torch.as_tensor(to_padl_quats(frames[:, at : at + 4]))
        else:  # revolute about DeepMimic z = padl -y: a rotation about +y by -angle
            half = -0.5 * torch.as_tensor(frames[:, at])
            zero = torch.zeros_like(half)
            local[joint] = torch.stack((torch.cos(half), zero, torch.sin(half), zero), dim=-1)
    qpos[:, 7:] = hinges_from_joint_rotations(local).numpy()  # right wrist stays 0
    return qpos


def import_deepmimic(path: str | Path) -> tuple[str, Clip, bool]:
    """Read one DeepMimic motion file -> (clip id, clip, loops)."""
    path = Path(path)
    frames, loop = read_frames(path)
    durations = frames[:-1, 0]
    fps = 1.0 / float(np.median(durations))
    fps = float(round(fps)) if abs(fps - round(fps)) < 0.01 else round(fps, 3)
    qpos = convert_frames(frames)
    if np.abs(durations - 1.0 / fps).max() > 1e-4:  # uneven frame times: resample
        qpos = resample_uniform(np.concatenate(([0.0], np.cumsum(durations))), qpos, fps)
    qpos = ground(qpos)
    check_qpos(qpos, str(path))
    return clip_id_from_path(path), Clip(fps=fps, qpos=qpos.astype(np.float32), source=f"deepmimic:{path.name}"), loop
