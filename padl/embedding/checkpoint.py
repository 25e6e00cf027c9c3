"""Checkpoint folders (DESIGN.md): config.yaml, model.pt (tensors only), metrics.json.

Written to a temporary folder and renamed into place, so a crash never leaves a
half-written checkpoint. Text-encoder weights are never included.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import torch
import yaml

from padl.errors import PadlError


def write_checkpoint(out: Path, config: dict, tensors: dict, metrics: dict) -> None:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial")
    old = out.with_name(f".{out.name}.old")
    for p in (tmp, old):
        if p.exists():
            shutil.rmtree(p)
    tmp.mkdir()
    (tmp / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    torch.save(tensors, tmp / "model.pt")
    (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if out.exists():
        os.replace(out, old)
    os.replace(tmp, out)
    if old.exists():
        shutil.rmtree(old)


def read_checkpoint(path: Path) -> tuple[dict, dict, dict]:
    path = Path(path)
    files = [path / n for n in ("config.yaml", "model.pt", "metrics.json")]
    if not all(f.is_file() for f in files):
        raise PadlError(f"{path}: not a checkpoint (needs config.yaml, model.pt, metrics.json)")
    try:
        config = yaml.safe_load(files[0].read_text())
        tensors = torch.load(files[1], weights_only=True, map_location="cpu")
        metrics = json.loads(files[2].read_text())
    except Exception as exc:
        raise PadlError(f"{path}: unreadable checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(config, dict) or not isinstance(tensors, dict):
        raise PadlError(f"{path}: unreadable checkpoint")
    return config, tensors, metrics
