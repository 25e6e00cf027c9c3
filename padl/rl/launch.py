"""`padl train` as a function: a request (what the user asked for) -> a checked config -> a run.

Every check that can refuse a request runs before anything is written: an exact resume takes
the run's saved config, accepting the flags of the command that started it where they equal the
run's and refusing any that differ (`--samples` alone may grow); a new run needs an empty folder;
a warm start needs a policy run trained under the same action mapping.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from padl.checkpoint import read_checkpoint
from padl.config import config_to_dict
from padl.errors import PadlError
from padl.rl.config import TrainConfig, make_run_env, train_config_from_saved
from padl.rl.device import resolve_device
from padl.rl.distributed import ranks_from_env, start, stop
from padl.rl.recipe import load_recipe, resolve_config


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


def _path_text(path: Path | None) -> str | None:
    return str(Path(path).resolve()) if path is not None else None


def _flat(data: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in data.items():
        if isinstance(value, dict) and key != "clip_weights":
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _flag_for(key: str, req: TrainRequest, recipe_keys: set[str]) -> str:
    """The flag of the request that set config key `key` (for a refusal's wording); `recipe_keys`:
    the keys its recipe sets."""
    for item in req.overrides:
        if item.partition("=")[0] == key:
            return f"--set {item}"
    for flag, name, value in (("--task", "task", req.task), ("--num-envs", "num_envs", req.num_envs),
                              ("--seed", "seed", req.seed)):
        if key == name and value is not None:
            return f"{flag} {value}"
    if key in recipe_keys:
        return f"--recipe {req.recipe}"
    return f"--preset {req.preset}"


def check_resume_flags(req: TrainRequest, cfg: TrainConfig, sources: dict | None) -> None:
    """A resume takes the flags of the command that started the run: each flag whose value equals
    the run's is accepted, one that differs is refused naming it and both values (`--samples`
    alone may grow). `sources`: the run's saved init, dataset and embedding (None: an older run
    that recorded none); a dataset or embedding not given is the run's own."""
    have = _flat(config_to_dict(cfg))
    # the keys the given flags set, each at the value the flags give it (defaults -> preset ->
    # recipe -> --task/--num-envs/--seed -> --set, as for a new run)
    keys = {item.partition("=")[0] for item in req.overrides}
    keys |= {k for k, v in (("task", req.task), ("num_envs", req.num_envs), ("seed", req.seed)) if v is not None}
    recipe_keys = set(_flat(load_recipe(req.recipe))) if req.recipe else set()
    keys |= recipe_keys
    if req.preset:
        keys |= set(_flat(load_recipe("paper")))  # what either preset decides
    asked = _flat(config_to_dict(resolve_config(req.recipe, req.preset or "cpu", req.overrides, task=req.task,
                                                num_envs=req.num_envs, seed=req.seed))) if keys else {}
    flags = {key: _flag_for(key, req, recipe_keys) for key in keys - {"samples"}}
    for key in sorted(flags, key=lambda k: (flags[k].startswith("--preset"), k)):  # the most specific flag first
        if have.get(key) != asked.get(key):
            raise PadlError(f"{flags[key]} gives {key}={asked.get(key)!r}, but the run in {req.out} has "
                            f"{key}={have.get(key)!r}; a resumed run keeps its settings (only --samples may grow)")
    _check_sources(req, sources)


def _check_sources(req: TrainRequest, sources: dict | None) -> None:
    """--init, --dataset and --embedding against what the run recorded."""
    for flag, name in (("--init", "init"), ("--dataset", "dataset"), ("--embedding", "embedding")):
        given = getattr(req, name)
        if given is None:
            continue
        if sources is None:
            if name == "init":
                raise PadlError(f"{req.out} does not record what it started from; resume it without --init")
            continue  # an older run: the flag is used as given
        if _path_text(given) != sources.get(name):
            raise PadlError(f"{flag} {given} differs from the run's {name} ({sources.get(name) or 'the built-in one'}); "
                            "a resumed run keeps its settings (only --samples may grow)")


def resolve_request(req: TrainRequest) -> TrainConfig:
    """The config the request trains under (for a resume: the run's own, to the new sample total;
    the run's dataset and embedding fill the request's where it names none)."""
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
    sources = saved.get("sources") if isinstance(saved.get("sources"), dict) else None
    check_resume_flags(req, cfg, sources)
    if sources is not None:
        for name in ("dataset", "embedding"):
            if getattr(req, name) is None and sources.get(name):
                setattr(req, name, Path(sources[name]))
    done = int(tensors["samples"])
    if req.samples is not None:
        cfg.samples = req.samples
    if cfg.samples <= done:
        raise PadlError(f"{req.out} already holds {done:,} samples; resume it with --samples above that")
    return cfg


def run_sources(req: TrainRequest) -> dict:
    """What the run reads besides its config, saved with it (config.yaml's `sources`): the run it
    warm-started from, its dataset and its embedding (None: the built-in ones)."""
    if req.resume:
        saved = read_checkpoint(req.out)[0].get("sources")
        if isinstance(saved, dict):
            return dict(saved)
    return {"init": _path_text(req.init), "dataset": _path_text(req.dataset), "embedding": _path_text(req.embedding)}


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
    if req.init is not None and req.resume and not (req.out / "model.pt").exists():
        raise PadlError("--init starts a new run; it cannot be combined with --resume")
    cfg = resolve_request(req)
    sources = run_sources(req)
    if not req.resume and (req.out / "model.pt").exists():
        raise PadlError(f"{req.out} already holds a run; use --resume to continue it")
    init, init_task = read_init(req.init, cfg) if req.init is not None and not req.resume else (None, None)
    if init is not None and ranks.main:
        fresh = [name for key, name in (("value", "value network"), ("discriminator", "discriminator")) if key not in init]
        if fresh:  # a slim export holds the policy and its normaliser only
            print(f"padl train: {req.init} holds no {' or '.join(fresh)}; "
                  f"the {' and the '.join(fresh)} start fresh", file=sys.stderr, flush=True)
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
                            device=device, ranks=ranks, sources=sources)
    except ValueError as exc:
        raise PadlError(str(exc)) from None
    finally:
        stop(ranks)
    metrics.pop("history", None)
    metrics["checkpoint"] = str(req.out.resolve())
    metrics["evaluate"] = f"padl eval task --checkpoint {req.out} --start standing --skill-text 'walk forward' --json"
    return metrics if ranks.main else None
