"""Captioned datasets: `dataset.yaml` with `clips: [{id, file, captions, weight, loop, mirror,
turn_rates_deg_s}]` (the last two optional: the clip variants a motion library may derive,
`padl.motion.variants`).

Paths are relative to the yaml and must stay inside its folder.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from padl.config import read_yaml
from padl.errors import PadlError
from padl.motion.clip import Clip, load_clip
from padl.motion.variants import entry_variants, parse_variant, turn_name

MANIFEST = "dataset.yaml"
MAX_CAPTIONS = 4
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass
class ClipEntry:
    id: str
    file: str
    captions: list[str]
    weight: float = 1.0
    loop: bool = False
    mirror: bool = False  # the library may add the clip's mirror image (padl.motion.variants)
    turn_rates_deg_s: list[float] = field(default_factory=list)  # ... and the clip turned at these rates

    @property
    def variants(self) -> list[str]:
        """The variant names this entry declares (mirror, turn:+20, ...)."""
        return entry_variants(self.mirror, self.turn_rates_deg_s)


@dataclass
class Dataset:
    root: Path  # the folder holding dataset.yaml
    clips: list[ClipEntry] = field(default_factory=list)

    def entry(self, clip_id: str) -> ClipEntry:
        for e in self.clips:
            if e.id == clip_id:
                return e
        raise PadlError(f"no clip {clip_id!r} in {self.root} (clips: {', '.join(e.id for e in self.clips)})")

    def captions(self) -> list[str]:
        """Every clip's captions, clip by clip."""
        return [c for e in self.clips for c in e.captions]

    def clip_path(self, entry: ClipEntry) -> Path:
        return self.root / entry.file

    def load_clip(self, clip_id: str) -> Clip:
        return load_clip(self.clip_path(self.entry(clip_id)))


def default_dataset_dir() -> Path:
    """The built-in captioned dataset shipped inside the package."""
    return Path(str(resources.files("padl.data") / "default")).resolve()


def check_clip_id(clip_id: object, where: str) -> str:
    if not isinstance(clip_id, str) or not _ID.match(clip_id):
        raise PadlError(f"{where}: clip id must be letters, digits, '_', '-' or '.', got {clip_id!r}")
    return clip_id


def check_captions(captions: object, where: str) -> list[str]:
    if not isinstance(captions, list) or not 1 <= len(captions) <= MAX_CAPTIONS:
        n = len(captions) if isinstance(captions, list) else "no list of"
        raise PadlError(f"{where}: needs 1 to {MAX_CAPTIONS} captions, got {n}")
    out = []
    for c in captions:
        if not isinstance(c, str) or not c.strip():
            raise PadlError(f"{where}: captions must be non-empty strings, got {c!r}")
        out.append(c.strip())
    return out


def _entry(raw: object, root: Path, k: int) -> ClipEntry:
    where = f"{root / MANIFEST}: clips[{k}]"
    if not isinstance(raw, dict):
        raise PadlError(f"{where}: must be a mapping")
    unknown = set(raw) - {"id", "file", "captions", "weight", "loop", "mirror", "turn_rates_deg_s"}
    if unknown:
        raise PadlError(f"{where}: unknown key(s) {', '.join(sorted(map(str, unknown)))}")
    for key in ("id", "file", "captions"):
        if key not in raw:
            raise PadlError(f"{where}: missing '{key}'")
    clip_id = check_clip_id(raw["id"], where)
    file = raw["file"]
    if not isinstance(file, str) or not file:
        raise PadlError(f"{where}: file must be a path string")
    resolved = (root / file).resolve()
    if Path(file).is_absolute() or not resolved.is_relative_to(root.resolve()):
        raise PadlError(f"{where}: file {file!r} lies outside the dataset folder")
    weight = raw.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0:
        raise PadlError(f"{where}: weight must be a positive number, got {weight!r}")
    loop = raw.get("loop", False)
    if not isinstance(loop, bool):
        raise PadlError(f"{where}: loop must be true or false, got {loop!r}")
    mirror = raw.get("mirror", False)
    if not isinstance(mirror, bool):
        raise PadlError(f"{where}: mirror must be true or false, got {mirror!r}")
    rates = raw.get("turn_rates_deg_s", [])
    if not isinstance(rates, list):
        raise PadlError(f"{where}: turn_rates_deg_s must be a list of rates (deg/s)")
    for rate in rates:
        if isinstance(rate, bool) or not isinstance(rate, (int, float)):
            raise PadlError(f"{where}: turn rate {rate!r} is not a number")
        parse_variant(turn_name(float(rate)))  # nonzero, finite, within the limit
    if len(set(rates)) != len(rates):
        raise PadlError(f"{where}: turn_rates_deg_s repeats a rate")
    return ClipEntry(clip_id, file, check_captions(raw["captions"], where), float(weight), loop, mirror,
                     [float(r) for r in rates])


def load_dataset(path: str | Path | None = None, check_clips: bool = False) -> Dataset:
    """Read a dataset folder (or its dataset.yaml); default: the built-in dataset.
    With `check_clips`, also load and validate every clip file it lists."""
    path = Path(path) if path is not None else default_dataset_dir()
    root = path.parent if path.is_file() else path
    manifest = root / MANIFEST
    if not manifest.is_file():
        raise PadlError(f"{root}: no {MANIFEST} found")
    raw = read_yaml(manifest, "dataset file")
    if not isinstance(raw, dict) or not isinstance(raw.get("clips"), list):
        raise PadlError(f"{manifest}: needs a top-level 'clips:' list")
    clips = [_entry(c, root, k) for k, c in enumerate(raw["clips"])]
    seen: set[str] = set()
    for c in clips:
        if c.id in seen:
            raise PadlError(f"{manifest}: clip id {c.id!r} appears twice")
        seen.add(c.id)
    dataset = Dataset(root=root, clips=clips)
    if check_clips:
        for c in clips:
            load_clip(dataset.clip_path(c))
    return dataset


def dataset_to_yaml(dataset: Dataset) -> str:
    clips = []
    for c in dataset.clips:
        row = {"id": c.id, "file": c.file, "captions": list(c.captions), "weight": c.weight, "loop": c.loop}
        if c.mirror:
            row["mirror"] = True
        if c.turn_rates_deg_s:
            row["turn_rates_deg_s"] = list(c.turn_rates_deg_s)
        clips.append(row)
    return yaml.safe_dump({"clips": clips}, sort_keys=False, allow_unicode=True, width=100)


def save_dataset(dataset: Dataset) -> None:
    """Write dataset.yaml atomically."""
    manifest = dataset.root / MANIFEST
    tmp = manifest.with_name(f".{MANIFEST}.partial")
    try:
        tmp.write_text(dataset_to_yaml(dataset))
        os.replace(tmp, manifest)
    finally:
        if tmp.exists():
            tmp.unlink()
