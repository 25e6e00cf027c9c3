"""PPO with the joint skill discriminator (PADL stage 2), for every task.

One iteration: `collect_rollout` (horizon control steps of every environment; skill rewards
from the discriminator; GAE), then `update` (epochs of PPO over shuffled minibatches, the
discriminator trained on the same schedule with real transitions of each sample's clip, the
policy's transitions, and transitions of other clips paired with the sample's z). `train` runs
iterations to the config's sample count, logging a history row each and checkpointing.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import torch
from torch import Tensor

from padl.env.task_env import TaskEnv
from padl.rl.config import TrainConfig
from padl.rl.discriminator import JointDiscriminator
from padl.rl.distributed import Ranks, broadcast_modules, check_in_sync, gather_stats, gather_to_rank0, rank0_decides
from padl.rl.networks import GaussianPolicy, ValueNet
from padl.rl.normalizer import RunningNormalizer
from padl.rl.phases import PhaseTimes, per_sample_us
from padl.rl.precision import resolve_bf16
from padl.rl.rollout import collect_rollout
from padl.rl.run_checkpoint import rank_state, read_history, restore_trainer, save_run, trainer_state
from padl.rl.threads import torch_threads
from padl.rl.update import update
from padl.rl.warm_start import warm_start


class Trainer:
    """The networks, optimisers and normalisers of one run, with the environments' current
    observations and episode lengths."""

    def __init__(self, env: TaskEnv, cfg: TrainConfig, device: torch.device | str = "cpu", ranks: Ranks = Ranks()):
        self.env, self.cfg, self.device, self.ranks = env, cfg, torch.device(device), ranks
        torch.manual_seed(cfg.seed + ranks.rank)
        obs, act, lat = env.obs_size, env.action_size, env.latent_dim
        self.obs_norm = RunningNormalizer(obs)
        self.disc_norm = RunningNormalizer(env.char_obs_size)
        self.policy = GaussianPolicy(obs, act, cfg.network, bf16=resolve_bf16(cfg.network.bf16_policy, self.device))
        self.bf16 = resolve_bf16(cfg.network.bf16, self.device)
        self.value = ValueNet(obs, cfg.network, bf16=self.bf16)
        self.disc = JointDiscriminator(env.char_obs_size, lat, cfg.network.disc_hidden, bf16=self.bf16)
        for module in (self.obs_norm, self.disc_norm, self.policy, self.value, self.disc):
            module.to(self.device)
        if ranks.active:  # every rank starts from rank 0's networks
            broadcast_modules([self.policy, self.value, self.disc])
        params = [p for p in list(self.policy.parameters()) + list(self.value.parameters()) if p.requires_grad]
        fused = {"fused": True} if cfg.ppo.fused_adam else {}
        self.optimizer = torch.optim.Adam(params, lr=cfg.ppo.lr, **fused)
        self.disc_optimizer = torch.optim.Adam(self.disc.parameters(), lr=cfg.discriminator.lr, **fused)
        self.times = PhaseTimes()  # wall seconds per phase of this process's iterations (padl.rl.phases)
        self.samples = 0
        self.iteration = 0
        self.sources: dict | None = None  # the run's init, dataset and embedding, saved with it (padl.rl.launch)
        # facing uses a constant 1; location and strike adapt lambda towards their reward target
        self.task_weight = cfg.reward.task_weight_init if env.task.reward_target is not None else 1.0
        self.last_track_weight = 0.0
        # torch threads for the update and the batch passes after a rollout (0: one per core)
        self.update_threads = cfg.ppo.update_threads or os.cpu_count() or 1
        self.obs = env.reset().to(self.device)
        self.episode_len = torch.zeros(env.num_envs)
        self.finished_lengths: list[float] = []

    @property
    def gather(self):
        """How the normalisers see every rank's batch (None for one process)."""
        return gather_stats if self.ranks.active else None

    def rollout(self) -> dict[str, Tensor]:
        return collect_rollout(self)

    def update(self, batch: dict[str, Tensor]) -> dict[str, float]:
        return update(self, batch)

    def warm_start(self, tensors: dict, source_task: str | None = None) -> None:
        warm_start(self, tensors, source_task)

    def state_tensors(self) -> dict:
        return trainer_state(self)

    def restore(self, tensors: dict) -> None:
        restore_trainer(self, tensors)

    def track_weight(self) -> float:
        """The tracking reward's weight now: falling linearly to 0 over tracking.anneal_samples."""
        t = self.cfg.tracking
        if t.weight <= 0:
            return 0.0
        return t.weight * max(0.0, 1.0 - self.samples / max(t.anneal_samples, 1))

    def history_row(self, batch: dict[str, Tensor], stats: dict[str, float]) -> dict:
        lengths = self.finished_lengths[-200:]
        return {"samples": self.samples, "skill_reward": round(batch["reward"].mean().item(), 4),
                "task_reward": round(batch["task_reward"].mean().item(), 4), "task_weight": round(self.task_weight, 4),
                "episode_steps": round(sum(lengths) / len(lengths), 2) if lengths else None,
                "physics_restarts": batch["physics_restarts"],
                "track_reward": round(batch["track_reward"].mean().item(), 4),
                "track_weight": round(self.last_track_weight, 4), **{k: round(v, 5) for k, v in stats.items()}}


def crossed_snapshot(samples: int, batch: int, every: int) -> bool:
    """Whether the batch that brought the run to `samples` crossed a multiple of `every` (> 0)."""
    return every > 0 and samples // every > (samples - batch) // every


def planned_samples(start: int, target: int, per_iteration: int) -> int:
    """The samples a run from `start` to `target` ends at: whole iterations, so up to one batch past."""
    return start + -(-max(target - start, 0) // per_iteration) * per_iteration


def snapshot_dir(out: Path, samples: int) -> Path:
    return Path(out) / "snapshots" / f"{samples:09d}"


def train(env: TaskEnv, cfg: TrainConfig, out: Path, progress: bool = True, resume: bool = False,
          init: dict | None = None, init_task: str | None = None, device: torch.device | str = "cpu",
          ranks: Ranks = Ranks(), sources: dict | None = None) -> dict:
    """Train until `cfg.samples` control samples; checkpoint at the end (and every ~5 minutes).
    With `resume`, continue the run saved in `out` exactly where it stopped; with `init`
    (another run's tensors, trained on `init_task`), warm-start the networks from it. `sources`
    (the run's init, dataset and embedding paths) is saved in config.yaml beside the config.
    -> the run's summary (metrics.json): samples, wall time (all legs), samples/s (this leg)."""
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    from padl.checkpoint import read_checkpoint

    trainer = Trainer(env, cfg, device, ranks)
    trainer.sources = sources
    history: list[dict] = []
    earlier_wall = 0.0
    if resume:
        _, tensors, saved = read_checkpoint(out)
        trainer.restore(tensors)
        history = read_history(out, trainer.samples)
        earlier_wall = float(saved.get("wall_s", 0.0))
    elif init is not None:
        trainer.warm_start(init, init_task)

    start = last_save = time.perf_counter()
    first = trainer.samples

    def summary() -> dict:
        wall = time.perf_counter() - start
        return {"samples": trainer.samples, "wall_s": round(earlier_wall + wall, 1),
                "samples_per_s": round((trainer.samples - first) / max(wall, 1e-9), 1),
                "phases": per_sample_us(trainer.times, trainer.samples - first)}

    main = ranks.main  # rank 0 alone logs and writes

    def save(where: Path, metrics: dict) -> None:
        if ranks.active:
            check_in_sync([trainer.policy, trainer.value, trainer.disc])
            parts = gather_to_rank0(rank_state(trainer))
            if main:
                save_run(where, trainer, metrics, history, parts)
        else:
            save_run(where, trainer, metrics, history)

    writer = None  # opened after the first iteration: a run that fails before it leaves no event file
    total = planned_samples(first, cfg.samples, env.num_envs * cfg.ppo.horizon * ranks.world_size)
    bar = tqdm(total=total, initial=first, unit="sample", desc=f"train {cfg.task}", disable=not (progress and main))
    stopping = _StopOnSignal()  # SIGTERM (a job's time limit) or Ctrl-C: finish the iteration, save, return
    try:  # an error mid-run still closes the bar first, so the error line comes last
        while trainer.samples < cfg.samples:
            if rank0_decides(stopping.asked, ranks, trainer.device):
                break
            batch = trainer.rollout()  # torch on one thread while the simulator steps (see rollout)
            with torch_threads(trainer.update_threads):
                stats = trainer.update(batch)
            row = trainer.history_row(batch, stats)
            history.append(row)
            if main and writer is None:
                writer = SummaryWriter(log_dir=str(out / "tensorboard"), purge_step=first or None)
            for key, value in row.items():
                if writer is not None and key != "samples" and value is not None:
                    writer.add_scalar(key, value, trainer.samples)
            step = batch["reward"].numel() * ranks.world_size
            bar.update(step)
            if crossed_snapshot(trainer.samples, step, cfg.snapshot_samples):
                save(snapshot_dir(out, trainer.samples), summary())
            bar.set_postfix(r_skill=row["skill_reward"], r_task=row["task_reward"], lam=row["task_weight"],
                            ep=row["episode_steps"], sps=int((trainer.samples - first) / (time.perf_counter() - start)))
            if rank0_decides(time.perf_counter() - last_save > cfg.checkpoint_s, ranks, trainer.device):
                save(out, summary())
                last_save = time.perf_counter()
    finally:
        stopping.restore()
        bar.close()
        if writer is not None:
            writer.close()
    metrics = summary()
    if ranks.active:
        metrics["world_size"] = ranks.world_size
    if stopping.asked:
        metrics["stopped"] = stopping.name  # resumable with --resume
    save(out, metrics)
    return {**metrics, "history": history}


class _StopOnSignal:
    """Records SIGTERM or SIGINT instead of dying of it, so the loop can save its last iteration
    (only in the main thread, where Python delivers signals; elsewhere a no-op). A second SIGINT
    interrupts at once."""

    def __init__(self):
        import signal
        import threading

        self.asked, self.name = False, None
        self._previous: dict = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                self._previous[sig] = signal.signal(sig, self._ask)

    def _ask(self, signum, frame) -> None:
        import signal

        if self.asked and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.asked, self.name = True, signal.Signals(signum).name

    def restore(self) -> None:
        import signal

        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
