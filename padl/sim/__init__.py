"""Physics backends behind one interface (`Simulator`)."""

import dataclasses

from padl.sim.base import SimConfig, SimState, Simulator
from padl.sim.scene import BlockConfig, SceneConfig

# "mjx:warp" names the mjx backend with MJX's Warp implementation (SimConfig.impl "warp")
BACKENDS = ("mujoco_cpu", "mjx", "mjx:warp")


def make_simulator(config: SimConfig, scene: SceneConfig | None = None) -> Simulator:
    """Construct the backend named by `config.backend`."""
    from padl.errors import PadlError

    if config.backend == "mujoco_cpu":
        from padl.sim.mujoco_cpu import MujocoCpuSimulator

        return MujocoCpuSimulator(config, scene)
    if config.backend in ("mjx", "mjx:warp"):
        from padl.sim.mjx import MjxSimulator

        if config.backend == "mjx:warp":
            config = dataclasses.replace(config, backend="mjx", impl="warp")
        return MjxSimulator(config, scene)
    raise PadlError(f"unknown simulator backend {config.backend!r} (known: {', '.join(BACKENDS)})")


__all__ = ["BACKENDS", "BlockConfig", "SceneConfig", "SimConfig", "SimState", "Simulator", "make_simulator"]
