"""A tiny thread pool whose helpers spin briefly before sleeping.

Waking a sleeping thread on a virtual machine can take a millisecond, as long as
the physics of a whole control step. Between two control steps the simulator is
idle only for the Python work of the environment (well under that), so helpers
spin through such gaps and only block after `spin_s` of idleness. The calling
thread does the first share of every job itself. Jobs must release the GIL
(MuJoCo's rollout does) for the shares to run in parallel.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class _Helper:
    def __init__(self, spin_s: float, poll_s: float, name: str):
        self.spin_s = spin_s
        self.poll_s = poll_s
        self.job: Callable[[], None] | None = None
        self.done = True
        self.error: BaseException | None = None
        self.closed = False
        self.wake = threading.Event()
        self.thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        idle_since = time.perf_counter()
        while True:
            job = self.job
            if job is not None:
                self.job = None
                try:
                    job()
                except BaseException as exc:  # handed to the caller in wait()
                    self.error = exc
                self.done = True
                idle_since = time.perf_counter()
            elif self.closed:
                return
            elif time.perf_counter() - idle_since > self.spin_s:
                self.wake.wait()
                self.wake.clear()
                idle_since = time.perf_counter()
            else:
                time.sleep(self.poll_s)  # yield the GIL, keep the core (nearly) awake


class SpinPool:
    """Run `len(jobs)` callables in parallel on the caller plus `helpers` threads."""

    def __init__(self, helpers: int, spin_s: float = 0.005, poll_s: float = 0.0):
        self._helpers = [_Helper(spin_s, poll_s, f"padl-sim-{i}") for i in range(helpers)]

    @property
    def size(self) -> int:
        return len(self._helpers) + 1

    def run(self, jobs: list[Callable[[], None]]) -> None:
        if len(jobs) > self.size:
            raise ValueError(f"at most {self.size} jobs at a time")
        helpers = self._helpers[: len(jobs) - 1]
        for helper, job in zip(helpers, jobs[1:]):
            helper.done = False
            helper.job = job
            helper.wake.set()
        try:
            jobs[0]()
        finally:
            for helper in helpers:
                while not helper.done:
                    time.sleep(0)
        for helper in helpers:
            if helper.error is not None:
                error, helper.error = helper.error, None
                raise error

    def close(self) -> None:
        for helper in self._helpers:
            helper.closed = True
            helper.wake.set()
        for helper in self._helpers:
            helper.thread.join()
