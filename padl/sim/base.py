"""Simulator interface shared by every physics backend.

A simulator holds N independent environments of one scene. The public template
methods (`reset`, `step`, `get_state`) validate their inputs and call a few
protected hooks that each backend implements; nothing above `padl.sim` touches
backend objects.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from padl.character.layout import QPOS_SIZE, CharacterLayout
from padl.errors import PadlError


@dataclass
class SimConfig:
    """Backend choice and stepping. Physics runs at the MJCF timestep (1/120 s);
    one control step is `substeps` physics steps (4 -> 30 Hz). Simulators draw no
    random numbers: the same resets and targets give bitwise the same states."""

    backend: str = "mujoco_cpu"  # mujoco_cpu | mjx | mjx:warp (mjx with impl warp)
    num_envs: int = 64
    substeps: int = 4
    threads: int = 0  # mujoco_cpu: stepping threads, 0 = one per CPU core
    # mjx only
    impl: str = "jax"  # MJX's implementation: jax (MuJoCo's JAX code) or warp (MuJoCo Warp; needs warp-lang)
    # float32 | float64 | auto: float64 for the JAX implementation on JAX's CPU device, else float32
    # (the Warp implementation computes in float32 only)
    precision: str = "auto"
    compile_cache: str = ""  # JAX's persistent compilation cache; "" = $PADL_CACHE_DIR/jax or ~/.cache/padl/jax
    naconmax: int = 0  # warp: contacts of all environments together (0: 64 per environment)
    njmax: int = 0  # warp: constraint rows per environment (0: 256)
    state_device: str = "cpu"  # where `get_state` hands the states to torch ("": JAX's own device, no copy)


@dataclass
class SimState:
    """State of every environment, float32 torch tensors, world frame, quaternions (w, x, y, z).

    N environments, B = 17 bodies, K target objects:
    root_pos (N,3) root_quat (N,4) root_lin_vel (N,3) root_ang_vel (N,3);
    dof_pos (N,31) dof_vel (N,31) hinge angles (rad) and rates (rad/s);
    body_pos (N,B,3) body_quat (N,B,4); body_contact (N,B) bool, touching the floor;
    object_pos (N,K,3) object_quat (N,K,4) object_lin_vel (N,K,3) object_ang_vel (N,K,3);
    character_obs (N, 140) or None: a backend may compute the character observation
    natively; it then equals `padl.character.observation.compute_character_observation`
    of this state.
    Treat every field as read-only: a backend may hand over its own buffers (mjx: through DLPack).
    unstable (N,) bool or None: the physics engine hit a NaN or a huge acceleration
    during the last step and restarted the environment from the model's default
    state (the rest of this state then describes that restart, not a motion).
    """

    root_pos: Tensor
    root_quat: Tensor
    root_lin_vel: Tensor
    root_ang_vel: Tensor
    dof_pos: Tensor
    dof_vel: Tensor
    body_pos: Tensor
    body_quat: Tensor
    body_contact: Tensor
    object_pos: Tensor
    object_quat: Tensor
    object_lin_vel: Tensor
    object_ang_vel: Tensor
    character_obs: Tensor | None = None
    unstable: Tensor | None = None

    def character_qpos(self) -> Tensor:
        """(N, 38): root position, root quaternion, 31 hinge angles."""
        return torch.cat((self.root_pos, self.root_quat, self.dof_pos), dim=-1)


class Simulator(ABC):
    """N environments of one scene stepped together."""

    layout: CharacterLayout
    num_envs: int
    num_objects: int
    object_names: tuple[str, ...]
    substeps: int
    control_dt: float
    device: torch.device = torch.device("cpu")  # where `get_state`'s tensors live

    def reset(
        self,
        env_ids: Tensor,
        qpos: Tensor,
        qvel: Tensor,
        object_qpos: Tensor | None = None,
        object_qvel: Tensor | None = None,
    ) -> None:
        """Set the character state (qpos (M,38), qvel (M,37)) of environments `env_ids` (M,).
        Objects go to `object_qpos` (M,K,7) / `object_qvel` (M,K,6) or, if None, to
        their scene placement at rest."""
        env_ids = torch.as_tensor(env_ids, dtype=torch.long).reshape(-1)
        m = env_ids.numel()
        if m == 0:
            return
        ids = env_ids.numpy()  # numpy's min/max: cheaper than torch's right after the physics
        if ids.min() < 0 or ids.max() >= self.num_envs:
            raise PadlError(f"env ids must lie in [0, {self.num_envs})")
        _check_shape("qpos", qpos, (m, QPOS_SIZE))
        _check_shape("qvel", qvel, (m, QPOS_SIZE - 1))
        if object_qpos is not None:
            _check_shape("object_qpos", object_qpos, (m, self.num_objects, 7))
        if object_qvel is not None:
            _check_shape("object_qvel", object_qvel, (m, self.num_objects, 6))
        self._reset_envs(env_ids, qpos, qvel, object_qpos, object_qvel)

    def step(self, pd_targets: Tensor) -> None:
        """Advance every environment by one control step towards PD targets (N, 31) in radians."""
        _check_shape("pd_targets", pd_targets, (self.num_envs, self.layout.num_dofs))
        if not _all_finite(pd_targets):
            raise PadlError("pd_targets contain NaN or inf")
        self._step(pd_targets)

    def get_state(self) -> SimState:
        return self._read_state()

    def step_physics_only(self, pd_targets: Tensor) -> None:
        """Only the substeps towards PD targets (N, 31): no validation, no state read-out
        (the reference that throughput benchmarks compare the environment step to)."""
        self._step_physics_only(pd_targets)

    @abstractmethod
    def save_physics_state(self) -> object:
        """An opaque copy of every environment's physics state (for replays and benchmarks;
        derived read-outs such as contact flags are not part of it)."""

    @abstractmethod
    def restore_physics_state(self, saved: object, read_out: bool = True) -> None:
        """Return every environment to a state from `save_physics_state`; with `read_out`
        also recompute what `get_state` reports (benchmarks that only step skip it)."""

    def synchronize(self) -> None:
        """Wait until the last step has finished (a backend that steps asynchronously returns
        from `step` early; timings must wait)."""

    def close(self) -> None:
        """Release threads and native resources."""

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @abstractmethod
    def _reset_envs(
        self, env_ids: Tensor, qpos: Tensor, qvel: Tensor,
        object_qpos: Tensor | None, object_qvel: Tensor | None,
    ) -> None: ...

    @abstractmethod
    def _step(self, pd_targets: Tensor) -> None: ...

    @abstractmethod
    def _read_state(self) -> SimState: ...

    @abstractmethod
    def _step_physics_only(self, pd_targets: Tensor) -> None: ...


PRECISIONS = ("auto", "float32", "float64")


def check_sim_config(config: SimConfig) -> None:
    """What every backend needs of its config."""
    if config.num_envs < 1:
        raise ValueError("num_envs must be at least 1")
    if config.substeps < 1:
        raise ValueError("substeps must be at least 1")
    check_physics_settings(config.precision, config.naconmax, config.njmax)


def check_physics_settings(precision: str, naconmax: int, njmax: int) -> None:
    """The mjx settings a run's config may also carry (its `sim` section)."""
    if precision not in PRECISIONS:
        raise PadlError(f"sim.precision must be auto, float32 or float64, got {precision!r}")
    if naconmax < 0 or njmax < 0:
        raise PadlError("sim.naconmax and sim.njmax must be >= 0 (0: the default size)")


def check_character_first(layout: CharacterLayout) -> None:
    """The character's bodies come first in the model, in padl order (read-outs slice them so)."""
    if not np.array_equal(layout.body_ids, np.arange(1, 1 + len(layout.body_names))):
        raise ValueError("character bodies must come first in the model, in padl order")


def _check_shape(name: str, t: Tensor, shape: tuple[int, ...]) -> None:
    if tuple(t.shape) != shape:
        raise PadlError(f"{name} must have shape {shape}, got {tuple(t.shape)}")


def _all_finite(t: Tensor) -> bool:
    """No NaN or inf in `t` (numpy for a plain CPU tensor: right after the physics,
    torch's dispatcher costs several times numpy's call)."""
    if t.device.type == "cpu" and not t.requires_grad:
        return bool(np.isfinite(t.numpy()).all())
    return bool(torch.isfinite(t).all())
