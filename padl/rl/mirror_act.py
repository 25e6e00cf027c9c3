"""Acting through the character's mirror.

The skeleton is left-right symmetric, so a policy that turns well one way can turn the other
way by acting in the mirror: it sees the mirror image of the state (the character reflected
about its sagittal plane, `padl.character.observation.mirrored_observation`, and the goal
reflected, `Task.goal_mirror_signs`) and its action is mirrored back
(`padl.character.mirror.mirror_hinges`). The skill latent is kept: a mirrored clip is the same
skill (a mirrored walk is a walk).

`MirrorConfig.side` names the side on which the policy acts through the mirror: with "left", an
environment whose target bears more than `above_deg` to the left goes through the mirror, so
that a policy that reaches targets on its right reaches those on its left the same way; "right"
the other way round; "off" never. The bearing is read off the goal in the observation (the
target's position or direction in the heading frame). An environment stays as it is until its
target bears more than `above_deg` to the other side (hysteresis): a character that has turned
toward a target on its left keeps acting through the mirror as it walks up to it, instead of
switching back and forth each time the target crosses its heading (docs/control.md has the
measurements that chose the rule).

Only the props break the symmetry: the sword (0.5 kg) stays in the right hand and the shield
(1.5 kg) on the left forearm, so the mirrored policy moves a character whose arms weigh a little
differently from the ones it imagines. A skill that uses one arm (a slash, a shield bash) is
done with the other arm through the mirror.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from padl.errors import PadlError

MIRROR_SIDES = ("off", "left", "right")


@dataclass
class MirrorConfig:
    """Acting through the mirror (`mirror:` in a config): evaluation, play and serve; training
    always acts as itself."""

    side: str = "off"  # off | left | right: where targets send the policy through the mirror
    above_deg: float = 30.0  # ... once their bearing exceeds this (degrees), back once it exceeds it the other way

    def __post_init__(self):
        if self.side not in MIRROR_SIDES:
            raise PadlError(f"mirror.side must be one of {', '.join(MIRROR_SIDES)}, got {self.side!r}")
        if not 0.0 <= self.above_deg < 180.0:
            raise PadlError(f"mirror.above_deg must lie in [0, 180), got {self.above_deg}")


def goal_bearing_deg(goal: Tensor, task_cls) -> Tensor | None:
    """(N, goal_dim) goals in the heading frame -> (N,) the target's bearing in degrees (0 ahead,
    positive to the left), None for a task whose goal holds no target."""
    dims = task_cls.target_xy_dims or task_cls.target_dir_dims
    if dims is None:
        return None
    return torch.rad2deg(torch.atan2(goal[:, dims[1]], goal[:, dims[0]]))


def mirror_mask(bearing: Tensor, config: MirrorConfig, before: Tensor | None = None) -> Tensor:
    """(N,) bearings (degrees) and (N,) bool the rows that acted through the mirror before
    (None: none did) -> (N,) bool the rows that act through it now: those whose target lies
    past `above_deg` on the config's side, and those that did before unless theirs lies past it
    on the other side."""
    before = torch.zeros_like(bearing, dtype=torch.bool) if before is None else before
    if config.side == "off":
        return torch.zeros_like(bearing, dtype=torch.bool)
    toward = bearing if config.side == "left" else -bearing
    return (toward > config.above_deg) | (before & (toward >= -config.above_deg))


def mirror_goal(goal: Tensor, task_cls) -> Tensor:
    """(N, goal_dim) heading-frame goals -> those of the mirrored scene."""
    signs = task_cls.goal_mirror_signs
    if len(signs) != goal.shape[-1]:
        raise PadlError(f"the {task_cls.name} task's goal has no mirror rule")
    return goal * torch.as_tensor(signs, dtype=goal.dtype, device=goal.device)


class MirrorActor:
    """A loaded policy's action for observations of known states, through the mirror where
    `config` says (module docstring)."""

    def __init__(self, act, task: str, config: MirrorConfig):
        from padl.character.kinematics import kinematic_tree
        from padl.character.layout import default_layout, load_character_model
        from padl.character.observation import observation_indices, observation_size
        from padl.env.tasks.tasks import TASKS

        self._act, self.config = act, config
        self.task_cls = TASKS[task]
        self.idx = observation_indices(default_layout())
        self.char_size = observation_size(self.idx, default_layout().num_dofs)
        self.tree = kinematic_tree(load_character_model())
        self.last_mirrored: Tensor | None = None  # (N,) bool: the rows of the last call that acted mirrored

    @property
    def active(self) -> bool:
        return self.config.side != "off" and (self.task_cls.target_xy_dims or self.task_cls.target_dir_dims) is not None

    def forget(self, rows: Tensor) -> None:
        """(N,) bool: these rows start afresh (a new episode): they act as themselves until
        their target lies past the threshold."""
        if self.last_mirrored is not None and self.last_mirrored.shape == rows.shape:
            self.last_mirrored = self.last_mirrored & ~rows

    @torch.no_grad()
    def act(self, obs: Tensor, state) -> Tensor:
        """(N, obs) policy inputs of `state` (a `padl.sim.SimState`) -> (N, 31) actions."""
        if not self.active:
            return self._act(obs)
        from padl.character.mirror import mirror_hinges
        from padl.character.observation import mirrored_observation

        c, g = self.char_size, self.task_cls.goal_dim
        before = self.last_mirrored if self.last_mirrored is not None and len(self.last_mirrored) == len(obs) else None
        mask = mirror_mask(goal_bearing_deg(obs[:, c:c + g], self.task_cls), self.config, before)
        self.last_mirrored = mask
        if not bool(mask.any()):
            return self._act(obs)
        mirrored = torch.cat((mirrored_observation(state, self.idx, self.tree).to(obs.dtype),
                              mirror_goal(obs[:, c:c + g], self.task_cls), obs[:, c + g:]), dim=-1)
        actions = self._act(torch.where(mask[:, None], mirrored, obs))
        return torch.where(mask[:, None], mirror_hinges(actions), actions)

