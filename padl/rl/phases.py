"""Where a training run's time goes: wall seconds per phase, summed over iterations.

`physics` is the simulator's step inside the rollout (substeps and state read-out), `rollout`
the whole rollout (physics included: the rest is policy, value and discriminator inference,
rewards, normalisers, storage), `update_ppo` the policy and value steps, `update_disc` the
discriminator steps with their demonstration sampling.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, fields


@dataclass
class PhaseTimes:
    """Seconds spent in each phase so far."""

    physics: float = 0.0
    rollout: float = 0.0
    update_ppo: float = 0.0
    update_disc: float = 0.0

    @contextmanager
    def timing(self, phase: str):
        """Adds the block's wall seconds to `phase`."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            setattr(self, phase, getattr(self, phase) + time.perf_counter() - t0)

    def minus(self, other: PhaseTimes) -> PhaseTimes:
        """The seconds spent since `other` was copied from these."""
        return PhaseTimes(**{f.name: getattr(self, f.name) - getattr(other, f.name) for f in fields(self)})

    def copy(self) -> PhaseTimes:
        return PhaseTimes(**{f.name: getattr(self, f.name) for f in fields(self)})


def per_sample_us(times: PhaseTimes, samples: int) -> dict[str, float]:
    """Microseconds per sample of each phase: physics_us, rollout_other_us (the rollout less its
    physics), update_ppo_us, update_disc_us, and their sum total_us."""
    scale = 1e6 / max(samples, 1)
    out = {"physics_us": times.physics * scale, "rollout_other_us": (times.rollout - times.physics) * scale,
           "update_ppo_us": times.update_ppo * scale, "update_disc_us": times.update_disc * scale}
    out["total_us"] = sum(out.values())
    return {k: round(v, 1) for k, v in out.items()}
