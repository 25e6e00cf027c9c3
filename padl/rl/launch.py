"""`padl train` as a function: a request (what the user asked for) -> a checked config -> a run.

Every check that can refuse a request runs before anything is written: an exact resume takes
the run's saved config and no changes to it; a new run needs an empty folder; a warm start
needs a policy run trained under the same action mapping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from padl.checkpoint import read_checkpoint
from padl.errors import PadlError
from padl.rl.config import TrainConfig, make_run_env, train_config_from_saved
from padl.rl.device import resolve_device
from padl.rl.distributed import ranks_from_env, start, stop
from padl.rl.recipe import resolve_config


@dataclass
class TrainRequest:
    """What `padl train` was asked for; None keeps the recipe's (or the default's) value."""

    out: Path | None = None  # the run folder
    recipe: str | None = None  # a shipped recipe name or a .yaml file
    preset: str | None = None  # cpu or paper (default cpu)
    overrides: list[str] = field(default_factory=list)  # "key=value" after the recipe
    task: str | None = None
    samples: int | None = None
    num_envs: int | None = None
    seed: int | None = None
    resume: bool = False  # continue the run in `out` exactly
    init: Path | None = None  # warm-start the networks from this run
    dataset: Path | None = None  # None: the built-in dataset
    embedding: Path | None = None  # None: the shipped embedding
    device: str = "cpu"  # where the learner runs: cpu, cuda, cuda:N
    backend: str = "mujoco_cpu"  # the physics: mujoco_cpu or mjx


def resolve_request(req: TrainRequest) -> TrainConfig:
    """The config the request trains under (for a resume: the run's own, to the new sample total)."""
    if req.init is not None and req.resume:
        raise PadlError("--init starts a new run; it cannot be combined with --resume")
    if req.resume and (req.overrides or req.recipe or req.preset):  # an exact resume keeps its config
        raise PadlError("--set, --recipe and --preset change a run's config; they cannot be combined with --resume")
    if not req.resume:
        return resolve_config(req.recipe, req.preset or "cpu", req.overrides, task=req.task, samples=req.samples,
                              num_envs=req.num_envs, seed=req.seed)
    if req.out is None:
        raise PadlError("--resume needs --out RUN_DIR")
    saved, tensors, _ = read_checkpoint(req.out)
    if "train" not in saved:
        raise PadlError(f"{req.out}: not a policy run")
    if "optimizer" not in tensors:
        raise PadlError(f"{req.out} holds no training state (a policy average or export); "
                        "it cannot be resumed, only used with --init")
    cfg = train_config_from_saved(saved["train"], f"{req.out}/config.yaml")
    if req.task is not None and cfg.task != req.task:
        raise PadlError(f"{req.out} is a {cfg.task} run, not {req.task}")
    done = int(tensors["samples"])
    if req.samples is not None:
        cfg.samples = req.samples
    if cfg.samples <= done:
        raise PadlError(f"{req.out} already holds {done:,} samples; resume it with --samples above that")
    return cfg


def read_init(path: Path, cfg: TrainConfig) -> tuple[dict, str]:
    """The tensors and task of the run that warm-starts `cfg`'s networks, checked."""
    init_config, init, _ = read_checkpoint(path)
    if "policy" not in init or "train" not in init_config:
        raise PadlError(f"{path}: not a policy run")
    # the copied networks only act like the source under its action mapping
    source = train_config_from_saved(init_config["train"], f"{path}/config.yaml").env.action_offset
    if source != cfg.env.action_offset:
        raise PadlError(f"{path} was trained with env.action_offset={source}; add --set env.action_offset={source}")
    return init, init_config["train"]["task"]


def launch(req: TrainRequest, progress: bool = True) -> dict | None:
    """Check the request, build the environments and train. -> the run's summary (metrics.json);
    under torchrun every rank trains (`padl.rl.distributed`) and only rank 0 returns it."""
    import torch

    from padl.embedding.space import library_latents
    from padl.motion.dataset import load_dataset
    from padl.motion.library import MotionLibrary
    from padl.rl.trainer import train

    if req.out is None:
        raise PadlError("give --out RUN_DIR (or --show-config)")
    ranks = ranks_from_env()
    device = resolve_device(req.device)
    if device.type == "cuda" and device.index is None and ranks.active:
        device = resolve_device(f"cuda:{ranks.local_rank}")  # one GPU per rank on each machine
    cfg = resolve_request(req)
    if not req.resume and (req.out / "model.pt").exists():
        raise PadlError(f"{req.out} already holds a run; use --resume to continue it")
    init, init_task = read_init(req.init, cfg) if req.init is not None else (None, None)
    torch.set_num_threads(1)
    library = MotionLibrary(load_dataset(req.dataset), cfg.variants)
    latents = library_latents(req.embedding, library)
    try:
        # each rank its own episodes
        sim, env = make_run_env(cfg, library, latents, seed=cfg.seed + ranks.rank, backend=req.backend)
    except ValueError as exc:
        raise PadlError(str(exc)) from None
    start(ranks, device)
    try:
        with sim:
            metrics = train(env, cfg, req.out, progress=progress, resume=req.resume, init=init, init_task=init_task,
                            device=device, ranks=ranks)
    except ValueError as exc:
        raise PadlError(str(exc)) from None
    finally:
        stop(ranks)
    metrics.pop("history", None)
    metrics["checkpoint"] = str(req.out.resolve())
    metrics["evaluate"] = f"padl eval task --checkpoint {req.out} --start standing --skill-text 'walk forward' --json"
    return metrics if ranks.main else None
