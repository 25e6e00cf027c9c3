"""Throughput measurements shared by `padl bench` and `benchmarks/`."""

from __future__ import annotations

import time

import numpy as np
import torch
from tqdm import tqdm

from padl.env.actions import action_to_pd_targets
from padl.env.humanoid_env import HumanoidEnv
from padl.sim import SimConfig, make_simulator


def bench_sim(num_envs: int, seconds: float, threads: int = 0, seed: int = 0, block_steps: int = 30,
              backend: str = "mujoco_cpu") -> dict:
    """Control samples per second of the bare physics and of the full environment step,
    on the same states.

    env: `HumanoidEnv.step_pd_targets` = PD targets in, substeps, state read-out as
    torch tensors, fall detection, resets of fallen environments, observations out.
    physics: the same substeps alone (`Simulator.step_physics_only`), replayed from
    the very states and targets the environment steps started from.
    rollout: the same again with MuJoCo's own `mujoco.rollout` (one call over all
    environments, `threads` threads): the reference the environment step is held to
    (mujoco_cpu only; None for another `backend`).

    The three alternate in blocks of `block_steps` control steps until each has run for
    `seconds`, so machine noise hits them alike. Actions are drawn ahead of time from
    N(0, 0.5^2) and converted to PD targets; only the steps themselves are timed.
    """
    sim = make_simulator(SimConfig(backend=backend, num_envs=num_envs, threads=threads))
    try:
        env = HumanoidEnv(sim)
        gen = torch.Generator().manual_seed(seed)
        actions = 0.5 * torch.randn(32, num_envs, env.action_size, generator=gen)
        targets = [action_to_pd_targets(a, env.actions) for a in actions]
        env.reset()
        env.step_pd_targets(targets[0])  # warm-up: first-call allocations
        times = {"env": 0.0, "physics": 0.0, "rollout": 0.0}
        steps = {"env": 0, "physics": 0, "rollout": 0}
        reference = _RolloutReference(sim) if backend == "mujoco_cpu" else None
        if reference is None:
            del times["rollout"], steps["rollout"]
        k = 0
        fmt = "{l_bar}{bar}| {n:.1f}/{total:.0f} s"
        with tqdm(total=len(times) * seconds, desc="bench sim", unit="s", leave=False, bar_format=fmt) as bar:
            while min(times.values()) < seconds:
                block = []
                for _ in range(block_steps):
                    target = targets[k % len(targets)]
                    k += 1
                    block.append((sim.save_physics_state(), target))
                    t0 = time.perf_counter()
                    env.step_pd_targets(target)
                    sim.synchronize()
                    times["env"] += time.perf_counter() - t0
                resume = sim.save_physics_state()
                for saved, target in block:
                    sim.restore_physics_state(saved, read_out=False)
                    sim.synchronize()
                    t0 = time.perf_counter()
                    sim.step_physics_only(target)
                    sim.synchronize()
                    times["physics"] += time.perf_counter() - t0
                for saved, target in block if reference is not None else ():
                    times["rollout"] += reference.step(saved, target)
                sim.restore_physics_state(resume, read_out=False)
                for key in steps:
                    steps[key] += block_steps
                bar.update(min(sum(times.values()), len(times) * seconds) - bar.n)
        physics = steps["physics"] * num_envs / times["physics"]
        envs = steps["env"] * num_envs / times["env"]
        stock = steps["rollout"] * num_envs / times["rollout"] if reference is not None else None
        if reference is not None:
            reference.close()
        return {
            "backend": backend,
            "num_envs": num_envs,
            "threads": getattr(sim, "threads", None),
            "substeps": sim.substeps,
            "physics_samples_per_s": round(physics, 1),
            "env_samples_per_s": round(envs, 1),
            "rollout_samples_per_s": round(stock, 1) if stock else None,
            "ratio": round(envs / physics, 4),
            "env_over_rollout": round(envs / stock, 4) if stock else None,
        }
    finally:
        sim.close()


class _RolloutReference:
    """`mujoco.rollout` over the simulator's model and saved states (its full-physics rows),
    the PD targets as the position actuators' controls for every substep."""

    def __init__(self, sim):
        import mujoco
        from mujoco import rollout

        self.model, self.substeps, self.num_dofs = sim.model, sim.substeps, sim.layout.num_dofs
        self.threads = sim.threads
        self.runner = rollout.Rollout(nthread=self.threads)
        self.datas = [mujoco.MjData(self.model) for _ in range(self.threads)]
        n = sim.num_envs
        self.models = [self.model] * n
        self.ctrl = np.zeros((n, self.substeps, self.model.nu))
        nstate = mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.out_state = np.zeros((n, self.substeps, nstate))
        self.out_sensors = np.zeros((n, self.substeps, self.model.nsensordata))

    def step(self, state: np.ndarray, pd_targets: torch.Tensor) -> float:
        """One control step of every environment from `state`; -> the seconds it took."""
        self.ctrl[:, :, : self.num_dofs] = pd_targets.numpy()[:, None, :]
        t0 = time.perf_counter()
        self.runner.rollout(self.models, self.datas, state, self.ctrl, nstep=self.substeps, skip_checks=True,
                            state=self.out_state, sensordata=self.out_sensors)
        return time.perf_counter() - t0

    def close(self) -> None:
        self.runner.close()


def warm_up_step(sim) -> None:
    """One control step towards the current joint angles, then every state back as it was: a
    backend that compiles its step (mjx) compiles, or loads from its cache, here rather than in
    the timed part of a measurement, which then starts where it would have started."""
    saved = sim.save_physics_state()
    sim.step(sim.get_state().dof_pos.float())
    sim.synchronize()
    sim.restore_physics_state(saved)


def bench_train(num_envs: int | None, samples: int, device: str = "cpu", preset: str = "cpu", threads: int = 0,
                seed: int = 0, backend: str = "mujoco_cpu", recipe: str | None = None,
                overrides: list[str] | None = None, sim_seconds: float = 5.0) -> dict:
    """End-to-end training samples/s of a run of `samples` control samples (in a temporary folder,
    deleted after) with the learner on `device` and the physics on `backend` (mujoco_cpu: on
    `threads` threads), timed after one warm-up step (`warm_up_step`), with where the time went.

    Without `recipe`: a fresh skill-task run at the defaults (`preset`'s networks). With it: the
    recipe's settings (task, environments, PPO, networks, clip weights), warm-started from its
    documented start (`padl.rl.recipe.recipe_start`; from scratch where there is none);
    `num_envs` (None: the recipe's) and `overrides` (`--set`) change it. Before the run,
    `bench_sim` measures the environment step at the same number of environments in this
    process for `sim_seconds` each (0: skipped), and `train_over_env` is the ratio."""
    import tempfile
    from pathlib import Path

    from padl.embedding.space import library_latents
    from padl.motion.dataset import load_dataset
    from padl.motion.library import MotionLibrary
    from padl.rl.config import make_run_env
    from padl.rl.device import resolve_device
    from padl.rl.launch import read_init
    from padl.rl.recipe import recipe_start, resolve_config
    from padl.rl.trainer import train

    dev = resolve_device(device)
    cfg = resolve_config(recipe, preset, overrides, num_envs=num_envs, samples=samples, seed=seed)
    cfg.snapshot_samples, cfg.checkpoint_s = 0, 1e9  # nothing written while timed
    start = recipe_start(recipe) if recipe is not None else None
    init, init_task = read_init(start, cfg) if start is not None else (None, None)
    env_rate = None
    if sim_seconds > 0:
        torch.set_num_threads(1)  # as `padl bench sim`: the simulator's threads own the cores
        env_rate = bench_sim(cfg.num_envs, sim_seconds, threads=threads, seed=seed, backend=backend)["env_samples_per_s"]
    library = MotionLibrary(load_dataset(), cfg.variants)
    sim, env = make_run_env(cfg, library, library_latents(None, library), threads=threads, backend=backend)
    with tempfile.TemporaryDirectory() as tmp, sim:
        warm_up_step(sim)  # the first step's compilation is not training throughput
        metrics = train(env, cfg, Path(tmp) / "run", progress=False, device=dev, init=init, init_task=init_task)
    rate = metrics["samples_per_s"]
    phases = {k: v for k, v in metrics["phases"].items() if k != "total_us"}
    return {"backend": backend, "num_envs": cfg.num_envs, "samples": metrics["samples"], "device": str(dev),
            "preset": preset, "recipe": recipe, "task": cfg.task, "start": str(start) if start else None,
            "threads": getattr(sim, "threads", None), "wall_s": metrics["wall_s"], "train_samples_per_s": rate,
            **phases, "env_samples_per_s": env_rate,
            "train_over_env": round(rate / env_rate, 4) if env_rate else None}
