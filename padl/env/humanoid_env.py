"""Vectorised humanoid environment on `padl.sim`: actions in, observations out.

This is the foundation version: it resets environments to the standing pose
and ends an episode when the character falls. Tasks, skill latents and
reference-state initialisation build on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.character.observation import observation_indices, observation_size, observe_state
from padl.env.actions import action_to_pd_targets, make_action_mapping
from padl.sim.base import SimState, Simulator


@dataclass
class StandingEnvConfig:
    fall_height: float = 0.3  # pelvis below this (m) counts as a fall
    fall_on_contact: bool = True  # any body other than the feet touching the floor is a fall
    standing_height: float = 0.89


@dataclass
class StepResult:
    obs: Tensor  # (N, 140) observation after the step (after resets for fallen envs)
    fallen: Tensor  # (N,) bool, environments that fell (or the physics restarted) this step and were reset
    state: SimState  # simulator state before the resets


def non_foot_mask(layout) -> Tensor:
    """(B,) bool: True for every body except the feet."""
    mask = torch.ones(len(layout.body_names), dtype=torch.bool)
    mask[torch.as_tensor(layout.foot_bodies)] = False
    return mask


def compute_fallen(
    root_height: Tensor, body_contact: Tensor, non_foot_mask: Tensor, fall_height: float | Tensor, on_contact: bool,
    body_height: Tensor | None = None, contact_height: float | None = None,
) -> Tensor:
    """(N,), (N,B) bool, (B,) bool -> (N,) bool: the pelvis below `fall_height` (a number or
    one per environment) or a non-foot body on the floor. With `contact_height` (ASE's
    rule), a non-foot contact counts only while some non-foot body's origin, `body_height`
    (N,B), is below that height (so a sword tip or a hand brushing the floor is no fall)."""
    fallen = root_height < fall_height
    if on_contact:
        touching = (body_contact & non_foot_mask).any(dim=-1)
        if contact_height is not None:
            touching = touching & ((body_height < contact_height) & non_foot_mask).any(dim=-1)
        fallen = fallen | touching
    return fallen


def physics_restarted(state: SimState) -> Tensor:
    """(N,) bool: environments the physics engine restarted this step (see `SimState.unstable`)."""
    if state.unstable is None:
        return torch.zeros(state.root_pos.shape[0], dtype=torch.bool)
    return state.unstable


MAX_SPEED = 1e3  # m/s or rad/s: a root or joint faster than this is an exploded simulation


def state_faulted(state: SimState, obs: Tensor) -> Tensor:
    """(N,) bool: environments whose step cannot be learned from: the physics engine restarted
    them, or their state or observation `obs` (N, F) holds NaN or inf, or a root or joint speed
    beyond MAX_SPEED (an exploded simulation the engine did not catch)."""
    speeds = torch.cat((state.root_lin_vel, state.root_ang_vel, state.dof_vel), dim=1)
    finite = torch.isfinite(obs).all(dim=1) & torch.isfinite(state.root_pos).all(dim=1)
    return physics_restarted(state) | ~finite | ~(speeds.abs() <= MAX_SPEED).all(dim=1)


class HumanoidEnv:
    def __init__(self, sim: Simulator, config: StandingEnvConfig | None = None):
        self.sim = sim
        self.config = config or StandingEnvConfig()
        self.num_envs = sim.num_envs
        self.actions = make_action_mapping(sim.layout)
        self.obs_indices = observation_indices(sim.layout)
        self.obs_size = observation_size(self.obs_indices, sim.layout.num_dofs)
        self.action_size = self.actions.size
        self._non_foot = non_foot_mask(sim.layout)
        self._standing = torch.as_tensor(default_qpos(self.config.standing_height), dtype=torch.float64)

    def reset(self, env_ids: Tensor | None = None) -> Tensor:
        """Put environments (default: all) back to the standing pose; returns all observations."""
        if env_ids is None:
            env_ids = torch.arange(self.num_envs)
        self._reset_standing(env_ids)
        return observe_state(self.sim.get_state(), self.obs_indices)

    def _reset_standing(self, env_ids: Tensor) -> None:
        m = env_ids.numel()
        self.sim.reset(env_ids, self._standing.expand(m, QPOS_SIZE), torch.zeros(m, QPOS_SIZE - 1, dtype=torch.float64))

    @torch.no_grad()
    def step(self, actions: Tensor) -> StepResult:
        """Policy actions (N, 31) -> one control step; see `step_pd_targets`."""
        return self.step_pd_targets(action_to_pd_targets(actions, self.actions))

    @torch.no_grad()
    def step_pd_targets(self, pd_targets: Tensor) -> StepResult:
        """PD targets (N, 31) in, state and observations out; fallen environments restart standing."""
        self.sim.step(pd_targets)
        state = self.sim.get_state()
        fallen = compute_fallen(
            state.root_pos[:, 2], state.body_contact, self._non_foot,
            self.config.fall_height, self.config.fall_on_contact,
        ) | physics_restarted(state)
        after = state
        fallen_ids = fallen.nonzero()[:, 0]
        if len(fallen_ids):
            self._reset_standing(fallen_ids)
            after = self.sim.get_state()
        return StepResult(obs=observe_state(after, self.obs_indices), fallen=fallen, state=state)
