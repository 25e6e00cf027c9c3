"""Clip files: `<id>.npz` with `fps` (scalar), `qpos` (T, 38) float32, optional `source`.

Nothing else is needed to replay a clip; velocities and body positions are derived.
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from padl.character.layout import QPOS_SIZE
from padl.errors import PadlError

QUAT_TOLERANCE = 1e-3


@dataclass
class Clip:
    fps: float
    qpos: np.ndarray  # (T, 38) float32: root position, root quaternion (w, x, y, z), 31 hinges
    source: str | None = None

    @property
    def num_frames(self) -> int:
        return int(self.qpos.shape[0])

    @property
    def duration(self) -> float:
        return (self.num_frames - 1) / self.fps


def validate_clip(clip: Clip, name: str = "clip") -> None:
    """Raise PadlError on anything a clip must not be."""
    fps = clip.fps
    if not isinstance(fps, (int, float, np.floating, np.integer)) or not np.isfinite(fps) or fps <= 0:
        raise PadlError(f"{name}: fps must be a positive number, got {fps!r}")
    q = clip.qpos
    if not isinstance(q, np.ndarray) or q.ndim != 2 or q.shape[1] != QPOS_SIZE:
        shape = getattr(q, "shape", None)
        raise PadlError(f"{name}: qpos must have shape (T, {QPOS_SIZE}), got {shape}")
    if not np.issubdtype(q.dtype, np.floating):
        raise PadlError(f"{name}: qpos must be floating point, got {q.dtype}")
    if q.shape[0] < 2:
        raise PadlError(f"{name}: a clip needs at least 2 frames, got {q.shape[0]}")
    if not np.isfinite(q).all():
        raise PadlError(f"{name}: qpos contains NaN or inf")
    norms = np.linalg.norm(q[:, 3:7].astype(np.float64), axis=1)
    if np.abs(norms - 1.0).max() > QUAT_TOLERANCE:
        bad = int(np.argmax(np.abs(norms - 1.0)))
        raise PadlError(f"{name}: root quaternion of frame {bad} is not unit length (norm {norms[bad]:.4f})")


def read_npy_header(f) -> tuple[tuple[int, ...], np.dtype]:
    """(shape, dtype) the .npy header at the file position of `f` declares (nothing allocated)."""
    from numpy.lib import format as npy_format

    version = npy_format.read_magic(f)
    read = npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0
    shape, _, dtype = read(f)
    return shape, dtype


def _check_declared_sizes(path: Path) -> None:
    """Refuse an .npz whose arrays declare more data than the archive holds (a header may claim
    any shape: numpy would allocate it before reading), before anything is allocated."""
    if not zipfile.is_zipfile(path):
        return  # np.load refuses it below
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            if not info.filename.endswith(".npy"):
                continue
            with archive.open(info) as f:
                shape, dtype = read_npy_header(f)
            declared = int(np.prod(shape, dtype=np.float64)) * max(dtype.itemsize, 1)
            if declared > info.file_size:
                raise PadlError(f"{path}: {info.filename} declares {shape} but holds {info.file_size} bytes")


def load_clip(path: str | Path) -> Clip:
    """Read and validate a clip file."""
    path = Path(path)
    try:
        _check_declared_sizes(path)
        with np.load(path, allow_pickle=False) as data:
            if "fps" not in data or "qpos" not in data:
                raise PadlError(f"{path}: a clip file needs 'fps' and 'qpos'")
            fps_arr = data["fps"]
            if fps_arr.shape != () or not np.issubdtype(fps_arr.dtype, np.number):
                raise PadlError(f"{path}: fps must be a scalar number")
            source = str(data["source"]) if "source" in data else None
            clip = Clip(fps=float(fps_arr), qpos=np.asarray(data["qpos"]), source=source)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise PadlError(f"{path}: not a readable clip file ({exc})") from None
    validate_clip(clip, str(path))
    clip.qpos = clip.qpos.astype(np.float32, copy=False)
    return clip


def save_clip(path: str | Path, clip: Clip) -> None:
    """Validate and write a clip atomically."""
    path = Path(path)
    validate_clip(clip, str(path))
    arrays = {"fps": np.float64(clip.fps), "qpos": clip.qpos.astype(np.float32)}
    if clip.source is not None:
        arrays["source"] = np.str_(clip.source)
    tmp = path.with_name(f".{path.name}.partial")
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
