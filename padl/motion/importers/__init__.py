"""Importers from other motion formats; `import_motions` is all-or-nothing."""

from __future__ import annotations

import os
from pathlib import Path

from tqdm import tqdm

from padl.config import read_yaml
from padl.errors import PadlError
from padl.motion.clip import save_clip
from padl.motion.dataset import MANIFEST, ClipEntry, Dataset, check_captions, load_dataset, save_dataset

FORMATS = ("deepmimic", "ase")


def _importer(fmt: str):
    if fmt == "deepmimic":
        from padl.motion.importers.deepmimic import import_deepmimic

        return import_deepmimic
    if fmt == "ase":
        from padl.motion.importers.ase import import_ase

        return import_ase
    raise PadlError(f"unknown format {fmt!r} (known: {', '.join(FORMATS)})")


def load_captions(path: Path) -> dict[str, list[str]]:
    raw = read_yaml(path, "captions file")
    if not isinstance(raw, dict):
        raise PadlError(f"{path}: captions must map clip ids to lists of captions")
    return {str(k): check_captions(v, f"{path}: {k}") for k, v in raw.items()}


def import_motions(sources: list[Path], fmt: str, out: Path, captions_file: Path | None = None) -> Dataset:
    """Convert every source, then write `out/<id>.npz` and merge `out/dataset.yaml`, each clip
    captioned from `captions_file` where it names the clip (it may name clips this import does
    not bring). Everything is converted and checked before anything is written."""
    importer = _importer(fmt)
    captions = load_captions(captions_file) if captions_file else {}
    if out.exists() and not out.is_dir():
        raise PadlError(f"--out {out} is not a folder")
    existing = load_dataset(out) if (out / MANIFEST).is_file() else Dataset(root=out, clips=[])
    converted = []
    seen: set[str] = set()
    for src in tqdm(sources, desc="import", unit="clip", leave=False):
        if not src.is_file():
            raise PadlError(f"{src}: no such file")
        clip_id, clip, loop = importer(src)
        if clip_id in seen:
            raise PadlError(f"two sources give the clip id {clip_id!r}")
        seen.add(clip_id)
        converted.append((clip_id, clip, loop))
    # a captions file may caption more clips than this import brings (a whole set's, for part of it)
    entries = {e.id: e for e in existing.clips}
    for clip_id, _, loop in converted:
        old = entries.get(clip_id)
        caps = captions.get(clip_id) or (old.captions if old else [clip_id.replace("_", " ")])
        entries[clip_id] = ClipEntry(clip_id, f"{clip_id}.npz", caps, old.weight if old else 1.0, loop)
    dataset = Dataset(root=out, clips=list(entries.values()))
    out.mkdir(parents=True, exist_ok=True)
    written = []
    try:
        for clip_id, clip, _ in converted:
            tmp = out / f".{clip_id}.import.npz"
            save_clip(tmp, clip)
            written.append((tmp, out / f"{clip_id}.npz"))
        for tmp, final in written:
            os.replace(tmp, final)
        written = []
        save_dataset(dataset)
    finally:
        for tmp, _ in written:
            if tmp.exists():
                tmp.unlink()
    return dataset
