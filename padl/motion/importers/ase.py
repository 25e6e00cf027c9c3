"""ASE poselib `SkeletonMotion` files -> padl clips.

The files are `np.save` of an OrderedDict (a pickle inside a .npy). They are read
with a restricted unpickler that resolves only the container and numpy types such
a file needs and refuses every other global, so a crafted file cannot run code.
Layout: rotation.arr (T, 17, 4) local rotations (x, y, z, w), root_translation.arr
(T, 3), skeleton_tree.{node_names, parent_indices.arr, local_translation.arr},
fps, is_local; z up.
"""

from __future__ import annotations

import io
import pickle
import re
from pathlib import Path

import numpy as np
import torch

from padl.character.layout import BODY_NAMES, JOINT_GROUPS
from padl.errors import PadlError
from padl.motion.clip import Clip, read_npy_header
from padl.motion.importers.common import check_qpos, ground, hinges_from_joint_rotations

_ALLOWED = {
    ("collections", "OrderedDict"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("builtins", "dict"),
    ("builtins", "list"),
    ("builtins", "tuple"),
    ("builtins", "bool"),
    ("builtins", "int"),
    ("builtins", "float"),
    ("builtins", "str"),
}


class RestrictedUnpickler(pickle.Unpickler):
    """Resolves only the globals in `_ALLOWED`; anything else is refused before it runs."""

    def find_class(self, module: str, name: str):
        if (module, name) not in _ALLOWED:
            raise pickle.UnpicklingError(f"refused to load {module}.{name}")
        return super().find_class(module, name)


def restricted_load_npy(path: Path) -> object:
    """Load a .npy file holding one pickled object, with the restricted unpickler."""
    try:
        with open(path, "rb") as f:
            _, dtype = read_npy_header(f)
            if dtype.hasobject:
                obj = RestrictedUnpickler(io.BytesIO(f.read())).load()
            else:
                raise PadlError(f"{path}: not an ASE SkeletonMotion file (plain {dtype} array)")
    except PadlError:
        raise
    except pickle.UnpicklingError as exc:
        raise PadlError(f"{path}: unsafe or corrupt pickle ({exc})") from None
    except Exception as exc:  # truncated files, bad headers, bad opcodes
        raise PadlError(f"{path}: not a readable .npy file ({type(exc).__name__}: {exc})") from None
    if isinstance(obj, np.ndarray) and obj.dtype == object and obj.shape == ():
        obj = obj.item()
    return obj


def _array(d: dict, key: str, path: Path) -> np.ndarray:
    node = d.get(key)
    arr = node.get("arr") if isinstance(node, dict) else None
    if not isinstance(arr, np.ndarray):
        raise PadlError(f"{path}: missing {key}.arr")
    return arr


def clip_id_from_path(path: Path) -> str:
    """RL_Avatar_Atk_Kick_Motion.npy -> Atk_Kick; characters a clip id cannot hold become "_"
    (RL_Avatar_Idle_Alert(0)_Motion.npy -> Idle_Alert_0)."""
    name = path.name
    for ext in (".npy",):
        if name.endswith(ext):
            name = name[: -len(ext)]
    if name.startswith("RL_Avatar_"):
        name = name[len("RL_Avatar_"):]
    if name.endswith("_Motion"):
        name = name[: -len("_Motion")]
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "clip"


def import_ase(path: str | Path) -> tuple[str, Clip, bool]:
    """Read one ASE SkeletonMotion .npy -> (clip id, clip, loops=False)."""
    path = Path(path)
    d = restricted_load_npy(path)
    if not isinstance(d, dict):
        raise PadlError(f"{path}: expected a SkeletonMotion dictionary")
    tree = d.get("skeleton_tree")
    if not isinstance(tree, dict) or list(tree.get("node_names", [])) != list(BODY_NAMES):
        raise PadlError(f"{path}: skeleton_tree.node_names must be padl's 17 bodies in order")
    if d.get("is_local") is not True:
        raise PadlError(f"{path}: only local rotations (is_local: true) are supported")
    fps = d.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) or not fps > 0:
        raise PadlError(f"{path}: fps must be a positive number")
    rot = np.asarray(_array(d, "rotation", path), dtype=np.float64)
    trans = np.asarray(_array(d, "root_translation", path), dtype=np.float64)
    t = rot.shape[0] if rot.ndim == 3 else -1
    if rot.shape != (t, len(BODY_NAMES), 4) or trans.shape != (t, 3) or t < 2:
        raise PadlError(f"{path}: rotation must be (T, 17, 4) and root_translation (T, 3) with T >= 2")
    if not (np.isfinite(rot).all() and np.isfinite(trans).all()):
        raise PadlError(f"{path}: contains NaN or inf")
    if (np.linalg.norm(rot, axis=-1) < 1e-6).any():
        raise PadlError(f"{path}: a rotation quaternion has zero length")
    wxyz = torch.as_tensor(rot[..., [3, 0, 1, 2]])
    qpos = np.zeros((t, 38))
    qpos[:, 0:3] = trans
    root = wxyz[:, 0].numpy()
    qpos[:, 3:7] = root / np.linalg.norm(root, axis=1, keepdims=True)
    local = {joint: wxyz[:, BODY_NAMES.index(body)] for joint, body, _ in JOINT_GROUPS}
    qpos[:, 7:] = hinges_from_joint_rotations(local).numpy()
    qpos = ground(qpos)
    check_qpos(qpos, str(path))
    return clip_id_from_path(path), Clip(fps=float(fps), qpos=qpos.astype(np.float32), source=f"ase:{path.name}"), False
