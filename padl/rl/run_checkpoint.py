"""A training run on disk: the trainer's state for an exact resume, and its history.

A run folder is a checkpoint folder (`padl.checkpoint`) whose model.pt holds the networks,
optimisers, normalisers, both random streams and the environments' state (`TaskEnv.state_dict`),
with `history.jsonl` beside it: one JSON row per iteration, written once, with the checkpoint.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from padl.checkpoint import write_checkpoint
from padl.config import config_to_dict
from padl.errors import PadlError

if TYPE_CHECKING:
    from padl.rl.trainer import Trainer

HISTORY = "history.jsonl"


def trainer_state(t: Trainer, ranks: list[dict] | None = None) -> dict:
    """Every tensor an exact resume needs; `ranks`: every rank's `rank_state` (data-parallel runs)."""
    state = {
        "policy": t.policy.state_dict(), "value": t.value.state_dict(), "discriminator": t.disc.state_dict(),
        "obs_norm": t.obs_norm.state_dict(), "disc_norm": t.disc_norm.state_dict(),
        "optimizer": t.optimizer.state_dict(), "disc_optimizer": t.disc_optimizer.state_dict(),
        "samples": torch.tensor(t.samples), "iteration": torch.tensor(t.iteration),
        "task_weight": torch.tensor(t.task_weight), **rank_state(t),
    }
    if ranks is not None:
        state["ranks"] = ranks
    return state


def rank_state(t: Trainer) -> dict:
    """What differs between the ranks of a data-parallel run: random stream and environments."""
    return {"torch_rng": torch.get_rng_state(), "env": t.env.state_dict(), "obs": t.obs.to("cpu", copy=True),
            "episode_len": t.episode_len.clone(), "finished_lengths": torch.tensor(t.finished_lengths[-1000:])}


def restore_trainer(t: Trainer, tensors: dict) -> None:
    """Load `trainer_state`'s tensors into a trainer built from the same config."""
    t.policy.load_state_dict(tensors["policy"])
    t.value.load_state_dict(tensors["value"])
    t.disc.load_state_dict(tensors["discriminator"])
    t.obs_norm.load_state_dict(tensors["obs_norm"])
    t.disc_norm.load_state_dict(tensors["disc_norm"])
    t.optimizer.load_state_dict(tensors["optimizer"])
    t.disc_optimizer.load_state_dict(tensors["disc_optimizer"])
    t.samples, t.iteration = int(tensors["samples"]), int(tensors["iteration"])
    t.task_weight = float(tensors["task_weight"])
    own = tensors
    if "ranks" in tensors or t.ranks.active:
        saved = len(tensors.get("ranks", [None]))
        if saved != t.ranks.world_size:
            raise PadlError(f"the run was trained on {saved} rank(s); resume it on {saved} "
                            f"(torchrun --nproc_per_node), not {t.ranks.world_size}")
        own = tensors["ranks"][t.ranks.rank]
    torch.set_rng_state(own["torch_rng"])
    t.env.load_state_dict(own["env"])
    t.obs = own["obs"].to(t.device, copy=True)
    t.episode_len = own["episode_len"].clone()
    t.finished_lengths = own["finished_lengths"].tolist()


def save_run(out: Path, t: Trainer, summary: dict, history: list[dict], ranks: list[dict] | None = None) -> None:
    """The checkpoint folder `out`: config, the trainer's state (with every rank's `ranks`),
    `summary` as metrics.json and the history rows as history.jsonl, renamed into place together."""
    text = "".join(json.dumps(row) + "\n" for row in history)
    config = {"train": config_to_dict(t.cfg)}
    if t.sources is not None:
        config["sources"] = t.sources
    write_checkpoint(out, config, trainer_state(t, ranks), summary, files={HISTORY: text})


def read_history(run: Path, samples: int | None = None) -> list[dict]:
    """The run's history rows, those past `samples` (the checkpoint's count) dropped: a history
    written just before its checkpoint was replaced may run ahead of it."""
    path = Path(run) / HISTORY
    if not path.is_file():
        return []
    rows = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            raise PadlError(f"{path}:{number}: not a JSON row") from None
        if not isinstance(row, dict) or not isinstance(row.get("samples"), int):
            raise PadlError(f"{path}:{number}: a history row needs its samples")
        rows.append(row)
    return [r for r in rows if samples is None or r["samples"] <= samples]
