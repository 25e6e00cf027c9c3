"""The tasks: goals sampled per episode, goal features in the heading frame, rewards.

A task owns nothing but its goals; the environment calls `reset` for the
environments it restarts (before their first observation), `goal_features`
for the observation, `reward` / `terminate` / `success` after each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.rotations import heading_angle, quat_to_tan_norm, rotate_about_z
from padl.env.tasks.rewards import (
    STRIKE_TIPPED,
    compute_block_up,
    compute_facing_error_deg,
    compute_facing_reward,
    compute_facing_toward,
    compute_location_reward,
    compute_point_direction,
    compute_stillness,
    compute_strike_reward,
)
from padl.errors import PadlError
from padl.sim.base import SimState


@dataclass
class TaskConfig:
    """Goal sampling, rewards and success rules of the tasks (`goal:` in a recipe)."""

    min_distance: float = 2.0  # m, nearest a location / strike block is placed (and a facing point)
    max_distance: float = 8.0  # m, farthest
    facing_success_deg: float = 15.0  # facing succeeds within this heading error
    location_success_m: float = 1.0  # location succeeds with the pelvis this close to the block
    facing_reward_cap: float = 0.5  # r_facing = min(d . d*, cap); the paper's 0.5 is flat within 60 deg, 1.0 pays to d*
    block_angle_deg: float = 180.0  # blocks lie within +-this of the start heading (180: any direction, the paper)
    block_angle_curriculum_samples: int = 0  # widen block_angle_deg linearly to 180 over this many samples (0: off)
    face_block_weight: float = 0.0  # block tasks: r_task += this x (facing . direction to the block); 0 = the paper
    location_near_m: float = 2.0  # location: r_task is a flat 0.8 inside this radius (the paper's 2 m)
    direction_block_m: float = 5.0  # facing warm-started from a block task reads d* as a block this far along it
    facing_point_prob: float = 0.0  # facing: share of episodes aimed at a point on the floor, re-aimed every step
    facing_still_weight: float = 0.0  # facing: r_task += this x exp(-|v|^2), v the pelvis's ground velocity (m/s)

    def __post_init__(self):
        if not 0.0 <= self.facing_point_prob <= 1.0:
            raise PadlError(f"goal.facing_point_prob must lie in [0, 1], got {self.facing_point_prob}")
        if self.facing_still_weight < 0:
            raise PadlError(f"goal.facing_still_weight must be >= 0, got {self.facing_still_weight}")


def block_angle_limit_deg(start_deg: float, curriculum_samples: int, samples: int) -> float:
    """The block directions' half-width: start_deg, widened linearly to 180 over
    curriculum_samples training samples (0: start_deg throughout)."""
    if curriculum_samples <= 0 or start_deg >= 180.0:
        return min(start_deg, 180.0)
    return min(180.0, start_deg + (180.0 - start_deg) * samples / curriculum_samples)


def _heading(state: SimState) -> tuple[Tensor, Tensor]:
    h = heading_angle(state.root_quat)
    return torch.cos(h), torch.sin(h)


def _facing(state: SimState) -> Tensor:
    """(N, 2) the character's facing direction on the floor (unit)."""
    return torch.stack(_heading(state), dim=-1)


def _to_heading(v: Tensor, cos: Tensor, sin: Tensor) -> Tensor:
    """World vectors (N, 3) or (N, 2) into the heading frame."""
    if v.shape[-1] == 2:
        return torch.stack((cos * v[:, 0] + sin * v[:, 1], -sin * v[:, 0] + cos * v[:, 1]), dim=-1)
    return rotate_about_z(v, cos, -sin)


def signed_bearing_deg(facing: Tensor, direction: Tensor) -> Tensor:
    """(N, 2) facing and (N, 2) target directions on the floor -> (N,) the target's bearing in
    degrees in (-180, 180]: 0 straight ahead, positive to the character's left (about +z)."""
    cross = facing[:, 0] * direction[:, 1] - facing[:, 1] * direction[:, 0]
    dot = (facing * direction).sum(dim=-1)
    return torch.rad2deg(torch.atan2(cross, dot))


SIDES = ("ahead", "left", "right", "behind")


def bearing_side(bearing_deg: float) -> str:
    """ahead |b| < 30, left 30 to 150, right -150 to -30, behind beyond 150 (degrees)."""
    if abs(bearing_deg) < 30:
        return "ahead"
    if abs(bearing_deg) > 150:
        return "behind"
    return "left" if bearing_deg > 0 else "right"


class Task:
    """The interface every task implements; by itself it asks for nothing (no goal, r_task = 0)."""

    name = "none"
    goal_dim = 0
    # the goal entries that hold the target's ground position relative to the pelvis (heading
    # frame x, y), where the goal has one: a warm start between such tasks carries them over
    target_xy_dims: tuple[int, int] | None = None
    # goal indices of a unit target direction on the floor in the heading frame (facing)
    target_dir_dims: tuple[int, int] | None = None
    num_blocks = 0
    reward_target: float | None = None
    # each goal entry's factor under the character's mirror (y -> -y in the heading frame):
    # -1 for lateral components of vectors and for roll / yaw of pseudo-vectors, 1 else
    goal_mirror_signs: tuple[float, ...] = ()

    def __init__(self, num_envs: int, config: TaskConfig | None = None, generator: torch.Generator | None = None):
        self.num_envs, self.config = num_envs, config or TaskConfig()
        self.generator = generator or torch.Generator().manual_seed(0)
        self.training_samples = 0  # set by the trainer before each rollout (curricula)

    def reset(self, ids: Tensor, root_xy: Tensor, root_heading: Tensor | None = None) -> tuple[Tensor, Tensor] | None:
        """Sample goals for environments `ids` whose characters restart at root_xy (M, 2) facing
        root_heading (M,) radians (None: 0); may return the blocks' (qpos (M,K,7), qvel (M,K,6))
        to place."""
        return None

    def goal_features(self, state: SimState) -> Tensor:
        return state.root_pos.new_zeros((self.num_envs, 0))

    def episode_state(self) -> dict[str, Tensor]:
        """The per-episode goal tensors an exact resume restores (name -> tensor; none here)."""
        return {}

    def load_episode_state(self, tensors: dict[str, Tensor]) -> None:
        """Restore `episode_state`'s tensors (those present: older runs may lack some)."""
        for name, value in self.episode_state().items():
            if name in tensors:
                value.copy_(tensors[name])

    def reward(self, state: SimState) -> Tensor:
        return state.root_pos.new_zeros(self.num_envs)

    def terminate(self, state: SimState) -> Tensor:
        return torch.zeros(self.num_envs, dtype=torch.bool)

    def success(self, state: SimState) -> Tensor:
        """Whether the task counts as done in this state (evaluation)."""
        return torch.zeros(self.num_envs, dtype=torch.bool)

    def target_bearing_deg(self, state: SimState) -> Tensor | None:
        """(N,) the target's bearing from the character's facing (`signed_bearing_deg`), None
        for a task without a target."""
        return None


class SkillTask(Task):
    """The skill task: no goal, r_task = 0; the skill reward alone trains the policy."""

    name = "skill"


class FacingTask(Task):
    """Face a target direction d* (sampled uniformly each episode; with goal.facing_point_prob,
    the direction to a point on the floor). Goal: d* in the heading frame."""

    name = "facing"
    goal_dim = 2
    target_dir_dims = (0, 1)
    goal_mirror_signs = (1.0, -1.0)

    def __init__(self, num_envs, config=None, generator=None):
        super().__init__(num_envs, config, generator)
        self.target = torch.zeros(num_envs, 2)
        self.target[:, 0] = 1.0
        self.point = torch.zeros(num_envs, 2)  # the target point of the episodes that have one
        self.is_point = torch.zeros(num_envs, dtype=torch.bool)

    def reset(self, ids, root_xy, root_heading=None):
        a = (torch.rand(len(ids), generator=self.generator) * 2 - 1) * math.pi
        self.target[ids] = torch.stack((torch.cos(a), torch.sin(a)), dim=-1)
        p = self.config.facing_point_prob
        if p > 0:  # no extra draws at 0: the paper's episodes stay as they were
            is_point = torch.rand(len(ids), generator=self.generator) < p
            dist = self.config.min_distance + torch.rand(len(ids), generator=self.generator) * (
                self.config.max_distance - self.config.min_distance)
            self.point[ids] = root_xy.float() + dist[:, None] * self.target[ids]
            self.is_point[ids] = is_point
        return None

    def episode_state(self):
        return {"target": self.target, "point": self.point, "is_point": self.is_point}

    def _aim(self, state) -> Tensor:
        """The target directions now (N,2): point episodes' re-aimed at their points."""
        if self.is_point.any():
            towards = compute_point_direction(state.root_pos[:, :2].float(), self.point, self.target)
            self.target = torch.where(self.is_point[:, None], towards, self.target)
        return self.target

    def goal_features(self, state):
        return _to_heading(self._aim(state), *_heading(state))

    def reward(self, state):
        r = compute_facing_reward(_facing(state), self._aim(state), self.config.facing_reward_cap)
        if self.config.facing_still_weight:  # turning on the spot pays more than walking round
            r = r + self.config.facing_still_weight * compute_stillness(state.root_lin_vel[:, :2].float())
        return r

    def success(self, state):
        return self.heading_error_deg(state) < self.config.facing_success_deg

    def heading_error_deg(self, state):
        """(N,) angle in degrees between the character's facing and the target direction."""
        return compute_facing_error_deg(_facing(state), self._aim(state))

    def target_bearing_deg(self, state):
        return signed_bearing_deg(_facing(state), self._aim(state))


class _BlockTask(Task):
    """Tasks with one target block, placed at a random distance and direction each episode."""

    num_blocks = 1

    def angle_limit_deg(self) -> float:
        """Half-width (degrees) of the directions blocks are placed in now, about the heading."""
        return block_angle_limit_deg(self.config.block_angle_deg, self.config.block_angle_curriculum_samples,
                                     self.training_samples)

    def reset(self, ids, root_xy, root_heading=None):
        m = len(ids)
        dist = self.config.min_distance + torch.rand(m, generator=self.generator) * (
            self.config.max_distance - self.config.min_distance)
        limit = self.angle_limit_deg()
        a = (torch.rand(m, generator=self.generator) * 2 - 1) * math.radians(limit)
        if limit < 180.0 and root_heading is not None:  # about the heading (180: any direction, world frame)
            a = a + root_heading.float()
        base = root_xy.double()
        qpos = torch.zeros(m, 1, 7, dtype=torch.float64)
        qpos[:, 0, 0] = base[:, 0] + dist * torch.cos(a)
        qpos[:, 0, 1] = base[:, 1] + dist * torch.sin(a)
        qpos[:, 0, 2] = 0.5  # half the block's height: standing on the floor
        qpos[:, 0, 3] = 1.0
        return qpos, torch.zeros(m, 1, 6, dtype=torch.float64)

    def _up(self, state):
        return compute_block_up(state.object_quat[:, 0])

    def face_block_bonus(self, state) -> Tensor:
        """(N,) face_block_weight * (facing . direction to the block); zeros when the weight is 0."""
        w = self.config.face_block_weight
        if w == 0:
            return state.root_pos.new_zeros(self.num_envs)
        return w * compute_facing_toward(_facing(state), state.root_pos[:, :2], state.object_pos[:, 0, :2])

    def distance(self, state):
        """(N,) horizontal distance from the pelvis to the block (m)."""
        return (state.object_pos[:, 0, :2] - state.root_pos[:, :2]).norm(dim=-1)

    def target_bearing_deg(self, state):
        return signed_bearing_deg(_facing(state), state.object_pos[:, 0, :2] - state.root_pos[:, :2])

    def bearing_deg(self, state) -> Tensor:
        """(N,) angle in degrees (0-180) between the character's facing and the direction to the block."""
        root = state.root_pos[:, :2]
        direction = compute_point_direction(root, state.object_pos[:, 0, :2], torch.zeros_like(root))
        return compute_facing_error_deg(_facing(state), direction)


class LocationTask(_BlockTask):
    """Go to the target block. Goal: its position relative to the pelvis (heading frame, 2-D)."""

    name = "location"
    goal_dim = 2
    target_xy_dims = (0, 1)
    reward_target = 0.15
    goal_mirror_signs = (1.0, -1.0)

    def goal_features(self, state):
        return _to_heading(state.object_pos[:, 0, :2] - state.root_pos[:, :2], *_heading(state))

    def reward(self, state):
        return (compute_location_reward(state.root_pos[:, :2], state.root_lin_vel[:, :2], state.object_pos[:, 0, :2],
                                        self.config.location_near_m)
                + self.face_block_bonus(state))

    def terminate(self, state):
        return self._up(state) < STRIKE_TIPPED  # knocking the target over ends the episode

    def success(self, state):
        return self.distance(state) < self.config.location_success_m


class StrikeTask(_BlockTask):
    """Knock the block over. Goal: its position, rotation (tangent/normal), linear and
    angular velocity, in the heading frame (3 + 6 + 3 + 3)."""

    name = "strike"
    goal_dim = 15
    target_xy_dims = (0, 1)
    reward_target = 0.3
    # position (3), rotation's tangent and normal (3 + 3), linear velocity (3): vectors;
    # angular velocity (3): a pseudo-vector
    goal_mirror_signs = (1.0, -1.0, 1.0) * 4 + (-1.0, 1.0, -1.0)

    def goal_features(self, state):
        cos, sin = _heading(state)
        rel = _to_heading(state.object_pos[:, 0] - state.root_pos, cos, sin)
        tn = quat_to_tan_norm(state.object_quat[:, 0]).view(-1, 2, 3)
        tn = torch.stack((_to_heading(tn[:, 0], cos, sin), _to_heading(tn[:, 1], cos, sin)), dim=1).flatten(1)
        lin = _to_heading(state.object_lin_vel[:, 0], cos, sin)
        ang = _to_heading(state.object_ang_vel[:, 0], cos, sin)
        return torch.cat((rel, tn, lin, ang), dim=-1)

    def reward(self, state):
        return (compute_strike_reward(state.root_pos[:, :2], state.root_lin_vel[:, :2], state.object_pos[:, 0, :2],
                                      state.object_quat[:, 0])
                + self.face_block_bonus(state))

    def success(self, state):
        return self._up(state) < STRIKE_TIPPED


TASKS = {t.name: t for t in (SkillTask, FacingTask, LocationTask, StrikeTask)}


def make_task(name: str, num_envs: int, config: TaskConfig | None = None, generator=None) -> Task:
    if name not in TASKS:
        raise PadlError(f"unknown task {name!r} (known: {', '.join(TASKS)})")
    return TASKS[name](num_envs, config, generator)
