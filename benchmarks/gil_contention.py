"""How one thread's work slows another's: a chunk's rollout and its read-out, alone and beside
a second thread, at Python's switch intervals.

    python benchmarks/gil_contention.py [--chunk 32] [--calls 40] [--rounds 3] [--switch-interval 0.005 0.0005]

The states are mid-motion: 20 control steps of `mujoco_cpu` under random actions N(0, 0.5^2)
from the standing start. Measured on the main thread, median of `--calls` calls:
- `rollout`: one `mujoco.rollout` call stepping `--chunk` environments 4 substeps (GIL-free
  in C; the calling thread takes the interpreter lock back when it returns);
- `readout`: the kinematics read-out of those environments (`BatchKinematics.compute`:
  MuJoCo C calls that release the lock, and small numpy operations that hold it).
Beside: nothing, another thread's rollouts (of other environments), another thread's
read-outs, or another thread spinning in Python. Every measurement runs once per round, the
rounds one after the other, so that a slow spell of the machine hits them alike. One JSON
line per measurement: the median over the rounds of each round's median, and the range.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from collections.abc import Callable

import mujoco
import numpy as np
import torch
from mujoco import rollout

from padl.character.layout import QPOS_SIZE
from padl.env.actions import action_to_pd_targets
from padl.env.humanoid_env import HumanoidEnv
from padl.errors import PadlError, exit_with_error
from padl.sim.base import SimConfig
from padl.sim.batch_kinematics import BatchKinematics
from padl.sim.mujoco_cpu import MujocoCpuSimulator

_SUBSTEPS = 4


class _Chunk:
    """`size` environments' states with their own rollout runner, MjData and kinematics model."""

    def __init__(self, model: mujoco.MjModel, states: np.ndarray, ctrl: np.ndarray):
        self.model, self.states, self.ctrl = model, states, ctrl
        self.models = [model] * len(states)
        self.runner = rollout.Rollout(nthread=0)
        self.data = [mujoco.MjData(model)]
        self.out_state = np.zeros((len(states), _SUBSTEPS, len(states[0])))
        self.out_sensors = np.zeros((len(states), _SUBSTEPS, model.nsensordata))
        self.kinematics = BatchKinematics(len(states))
        q0 = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME)
        self.qpos = np.ascontiguousarray(states[:, q0 : q0 + QPOS_SIZE])
        self.qvel = np.ascontiguousarray(states[:, q0 + model.nq : q0 + model.nq + QPOS_SIZE - 1])

    def step(self) -> None:
        self.runner.rollout(self.models, self.data, self.states, self.ctrl, nstep=_SUBSTEPS, skip_checks=True,
                            state=self.out_state, sensordata=self.out_sensors)

    def read_out(self) -> None:
        self.kinematics.compute(self.qpos, self.qvel)

    def close(self) -> None:
        self.runner.close()


def _mid_motion(num_envs: int, seed: int) -> tuple[mujoco.MjModel, np.ndarray, np.ndarray]:
    """A scene model, `num_envs` full-physics states after 20 random control steps, and
    controls (num_envs, substeps, nu) holding the next PD targets."""
    with MujocoCpuSimulator(SimConfig(num_envs=num_envs, substeps=_SUBSTEPS, threads=1)) as sim:
        env = HumanoidEnv(sim)
        gen = torch.Generator().manual_seed(seed)
        env.reset()
        for _ in range(20):
            env.step(0.5 * torch.randn(num_envs, env.action_size, generator=gen))
        targets = action_to_pd_targets(0.5 * torch.randn(num_envs, env.action_size, generator=gen), env.actions)
        ctrl = np.zeros((num_envs, _SUBSTEPS, sim.model.nu))
        ctrl[:, :, : targets.shape[1]] = targets.double().numpy()[:, None, :]
        return sim.model, sim.save_physics_state(), ctrl


def _median_ms(call: Callable[[], None], calls: int) -> float:
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def _spin(stop: threading.Event) -> None:
    x = 0
    while not stop.is_set():
        for i in range(1000):
            x += i


def _repeat(work: Callable[[], None]) -> Callable[[threading.Event], None]:
    def loop(stop: threading.Event) -> None:
        while not stop.is_set():
            work()

    return loop


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--chunk", type=int, default=32, help="environments per rollout and read-out")
    parser.add_argument("--calls", type=int, default=40, help="calls per measurement and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--switch-interval", type=float, nargs="+", default=[0.005, 0.0005],
                        help="seconds (sys.setswitchinterval); Python's default is 0.005")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        if min(args.chunk, args.calls, args.rounds) < 1 or min(args.switch_interval) <= 0:
            raise PadlError("--chunk, --calls and --rounds must be at least 1, --switch-interval above 0")
    except PadlError as exc:
        exit_with_error(exc)
    model, states, ctrl = _mid_motion(2 * args.chunk, args.seed)
    mine = _Chunk(model, states[: args.chunk], ctrl[: args.chunk])
    other = _Chunk(model, states[args.chunk :], ctrl[args.chunk :])
    backgrounds = {"nothing": None, "rollouts": _repeat(other.step), "readouts": _repeat(other.read_out),
                   "python": _spin}
    measurements = [(interval, measured, call, beside, background)
                    for interval in args.switch_interval
                    for measured, call in (("rollout", mine.step), ("readout", mine.read_out))
                    for beside, background in backgrounds.items()]
    medians: list[list[float]] = [[] for _ in measurements]
    default_interval = sys.getswitchinterval()
    try:
        mine.step(), mine.read_out()  # warm-up
        for _ in range(args.rounds):
            for i, (interval, _measured, call, _beside, background) in enumerate(measurements):
                sys.setswitchinterval(interval)
                medians[i].append(_measure_beside(call, background, args.calls))
    finally:
        sys.setswitchinterval(default_interval)
        mine.close()
        other.close()
    for (interval, measured, _call, beside, _background), ms in zip(measurements, medians):
        print(json.dumps({"measured": measured, "beside": beside, "chunk": args.chunk, "switch_interval_s": interval,
                          "median_ms": round(statistics.median(ms), 3), "min_ms": round(min(ms), 3),
                          "max_ms": round(max(ms), 3), "rounds": args.rounds}), flush=True)


def _measure_beside(call: Callable[[], None], background: Callable[[threading.Event], None] | None,
                    calls: int) -> float:
    """The median ms of `call` on this thread while `background` runs on another."""
    stop = threading.Event()
    thread = threading.Thread(target=background, args=(stop,)) if background else None
    if thread:
        thread.start()
        time.sleep(0.05)
    try:
        return _median_ms(call, calls)
    finally:
        stop.set()
        if thread:
            thread.join()

if __name__ == "__main__":
    main()
