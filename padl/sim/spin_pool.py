"""A minimal pool: the calling thread runs the first share of a job, helper threads
the others.

The caller waits for its helpers by yielding (`time.sleep(0)`), not sleeping:
the helpers are inside GIL-free MuJoCo calls then, so nothing competes for the
GIL, and the caller's core stays awake for the Python work that follows.
Helpers sleep on an event between jobs: measured on this 2-vCPU machine,
helpers that spun between jobs slowed the caller's Python by 0.3-0.4 ms per
control step (GIL and cache contention), more than any wake-up they saved.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class _Helper:
    def __init__(self, name: str):
        self.job: Callable[[], None] | None = None
        self.done = True
        self.error: BaseException | None = None
        self.closed = False
        self.wake = threading.Event()
        self.thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        while True:
            self.wake.wait()
            self.wake.clear()
            if self.closed:
                return
            job, self.job = self.job, None
            if job is None:
                continue
            try:
                job()
            except BaseException as exc:  # handed to the caller in run()
                self.error = exc
            self.done = True


class SpinPool:
    """Run up to `helpers + 1` callables in parallel: the first on the caller."""

    def __init__(self, helpers: int):
        self._helpers = [_Helper(f"padl-sim-{i}") for i in range(helpers)]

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
