"""Physics backends behind one interface (`Simulator`)."""

from padl.sim.base import SimConfig, SimState, Simulator
from padl.sim.scene import BlockConfig, SceneConfig

BACKENDS = ("mujoco_cpu", "mjx")


def make_simulator(config: SimConfig, scene: SceneConfig | None = None) -> Simulator:
    """Construct the backend named by `config.backend`."""
    from padl.errors import PadlError

    if config.backend == "mujoco_cpu":
        from padl.sim.mujoco_cpu import MujocoCpuSimulator

        return MujocoCpuSimulator(config, scene)
    if config.backend == "mjx":
        from padl.sim.mjx import MjxSimulator

        return MjxSimulator(config, scene)
    raise PadlError(f"unknown simulator backend {config.backend!r} (known: {', '.join(BACKENDS)})")


__all__ = ["BACKENDS", "BlockConfig", "SceneConfig", "SimConfig", "SimState", "Simulator", "make_simulator"]
