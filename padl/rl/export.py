"""Slim copies of task-policy runs for shipping: only what acting needs.

A training run's `model.pt` also holds the value network, the discriminator,
both optimisers, the simulator state and RNG states (5 MB and more for the cpu
preset); `padl play` and `padl serve` need the policy and its observation
normaliser only. The slim folder is still a checkpoint folder (docs/design.md:
config.yaml, model.pt, metrics.json) that `TaskPolicy.from_run` loads; it
cannot be resumed. With the critics (`critics=True`: the value network, the
discriminator and its normaliser, about 1.2 MB more) a warm start from it
(`padl train --init`) goes on with them instead of starting them fresh.
"""

from __future__ import annotations

from pathlib import Path

from padl.checkpoint import read_checkpoint, write_checkpoint
from padl.errors import PadlError

ACTING_TENSORS = ("policy", "obs_norm")
CRITIC_TENSORS = ("value", "discriminator", "disc_norm")


def export_policy(run: Path, out: Path, notes: dict | None = None, critics: bool = False,
                  mirror: str | None = None) -> None:
    """Write the acting part of the run in `run` to `out` (with `critics`, the value network
    and the discriminator too); `notes` (e.g. the training command and an evaluation) go into
    metrics.json beside the run's own summary. `mirror` (off, left, right) sets the export's
    `mirror.side`, the side on which it acts through the character's mirror
    (`padl.rl.mirror_act`; None: as the run's config says)."""
    from padl.rl.mirror_act import MirrorConfig

    config, tensors, metrics = read_checkpoint(run)
    if "train" not in config or any(k not in tensors for k in ACTING_TENSORS):
        raise PadlError(f"{run}: not a policy run")
    if mirror is not None:
        MirrorConfig(side=mirror)  # checked before anything is written
        config = {**config, "train": {**config["train"], "mirror": {**config["train"].get("mirror", {}), "side": mirror}}}
    keep = ACTING_TENSORS
    if critics:
        missing = [k for k in CRITIC_TENSORS if k not in tensors]
        if missing:
            raise PadlError(f"{run} holds no {', '.join(missing)} (a slim export?): nothing to keep them from")
        keep = ACTING_TENSORS + CRITIC_TENSORS
    summary = {k: v for k, v in metrics.items() if k != "history"}
    write_checkpoint(Path(out), config, {k: tensors[k] for k in keep}, {"source_run": summary, **(notes or {})})
