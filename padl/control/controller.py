"""The language-directed multi-task controller (PADL's Algorithm 1).

Every control step: the task command's task and object come from the parser
(cached per command), the skill latent z from the skill command through the
text side of the skill embedding (cached per command; optionally the slerp of
two commands' latents), and the chosen task's policy acts on the character
observation, that task's goal computed from the chosen object's state, and z.
Either command may change at any step.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import torch
from torch import Tensor

from padl.cache import BoundedDict
from padl.character.layout import QPOS_SIZE, default_qpos
from padl.character.observation import observation_indices, observation_size, observe_state
from padl.character.rotations import slerp
from padl.control.parser import TASKS, CommandParser, check_command
from padl.control.routing import Obstacle, Router
from padl.env.actions import action_to_pd_targets, make_action_mapping
from padl.env.tasks.tasks import FacingTask, SkillTask, make_task
from padl.errors import PadlError
from padl.rl.policy import LoadedPolicy
from padl.sim.base import SimState, Simulator
from padl.sim.scene import block_body_name

# the parser's choices, and the skill policy that acts when no task command is given
CONTROL_TASKS = (*TASKS, "skill")
DEFAULT_SKILL = "walk forward"  # the skill of a task command that names none


# m: the approach point's distance short of the target after a detour, per task (docs/control.md)
APPROACH_M = {"strike": 2.0}


def object_view(state: SimState, k: int) -> SimState:
    """The state with object k as the only (first) object: the view a one-block task policy sees."""
    return dataclasses.replace(
        state, object_pos=state.object_pos[:, k : k + 1], object_quat=state.object_quat[:, k : k + 1],
        object_lin_vel=state.object_lin_vel[:, k : k + 1], object_ang_vel=state.object_ang_vel[:, k : k + 1])


def task_towards(task: str, state: SimState, k: int) -> tuple[SkillTask, SimState]:
    """The training task `task` aimed at object k, and the one-object view of `state` it reads:
    its `goal_features` and `success` are then the policy's goal and the issue's success test
    (facing: the direction to the object)."""
    view = object_view(state, k)
    goal = make_task(task, state.root_pos.shape[0])
    if isinstance(goal, FacingTask):
        goal.target = torch.nn.functional.normalize(view.object_pos[:, 0, :2] - state.root_pos[:, :2], dim=-1)
    return goal, view


def task_goal(task: str, state: SimState, k: int | None) -> Tensor:
    """Goal features of `task` towards object k (N, goal_dim); the skill task has none (N, 0)."""
    if task == "skill":
        return state.root_pos.new_zeros((state.root_pos.shape[0], 0))
    goal, view = task_towards(task, state, k)
    return goal.goal_features(view)


def aimed_at(state: SimState, k: int, points: dict[int, tuple[float, float]]) -> SimState:
    """`state` with object k moved, for the characters in `points` (row -> floor point), to that
    point at rest: the view a policy reads to walk to a waypoint instead of the object."""
    pos, lin, ang = state.object_pos.clone(), state.object_lin_vel.clone(), state.object_ang_vel.clone()
    for row, (x, y) in points.items():
        pos[row, k, 0], pos[row, k, 1] = x, y
        lin[row, k], ang[row, k] = 0.0, 0.0
    return dataclasses.replace(state, object_pos=pos, object_lin_vel=lin, object_ang_vel=ang)


@dataclass
class ControlStep:
    task: str
    object: str | None  # None for the skill task
    skill: str
    actions: Tensor  # (N, 31)
    pd_targets: Tensor  # (N, 31)
    state: SimState  # after the step
    waypoints: dict[int, tuple[float, float]] = dataclasses.field(default_factory=dict)  # row -> detour point
    detour: str | None = None  # the block routed around (the first character's), if any


class Controller:
    """Drives every environment of `sim` (a scene with the parser's objects) from two commands."""

    def __init__(self, sim: Simulator, policies: dict[str, LoadedPolicy], parser: CommandParser, skill_space,
                 routing: bool = True, approach: bool = True):
        missing = [o for o in parser.objects if o not in sim.object_names]
        if missing:
            raise PadlError(f"the scene has no {missing[0]} object")
        self.sim, self.policies, self.parser, self.space = sim, policies, parser, skill_space
        layout = sim.layout
        self.obs_indices = observation_indices(layout)
        char = observation_size(self.obs_indices, layout.num_dofs)
        for task, p in policies.items():
            want = char + make_task(task, 1).goal_dim + skill_space.dim
            if p.obs_norm.mean.numel() != want:
                raise PadlError(f"the {task} policy takes {p.obs_norm.mean.numel()} inputs, not {want}: "
                                f"was it trained with this skill embedding ({skill_space.dim}-D)?")
        self._mappings = {t: make_action_mapping(layout, p.action_offset) for t, p in policies.items()}
        self._latents: BoundedDict[str, Tensor] = BoundedDict(1024)  # a live session sees endless new commands
        self.task_command: str | None = None
        self.skill_command: str | None = None
        self.blend: tuple[str, float] | None = None
        self.skill_is_default = False  # whether current()'s skill was DEFAULT_SKILL
        # location and strike go around blocks in the way (padl.control.routing); None: straight
        self.router = Router() if routing else None
        # after a detour, the strike heads for a point short of its block first, to meet it head-on
        self.approach_m = dict(APPROACH_M) if approach else {}
        self._radii = [float(math.hypot(*sim.model.geom(block_body_name(o)).size[:2])) for o in sim.object_names]
        self.last_waypoints: dict[int, tuple[float, float]] = {}
        self.last_detour: str | None = None
        self._fresh = True  # the next action starts a command afresh (a mirrored policy picks its side)

    def set_commands(self, task_command: str | None = None, skill_command: str | None = None,
                     blend: tuple[str, float] | None = None) -> list[str]:
        """Change the task command, the skill command, or the skill blend (a second skill command
        and its weight in [0, 1]); each takes effect at the next step. None keeps the current one;
        an empty task command clears it: the skill policy then performs the skill command alone.
        A skill command (or blend, or a task command's manner) that the parser's skill check does
        not understand changes nothing and keeps the current skill: -> the reasons, one per such
        command (empty when all were understood). A task command not understood is refused."""
        if blend is not None and not 0.0 <= blend[1] <= 1.0:  # check everything before changing anything
            raise PadlError("the blend weight must be in [0, 1]")
        for text in (task_command or None, skill_command, blend[0] if blend else None):
            if text is not None:
                check_command(text)
        notes = []
        kept = f"keeping the skill {self.skill_command or DEFAULT_SKILL!r}"
        if skill_command is not None and not self._skill_understood(skill_command, notes, kept):
            skill_command = None
        if blend is not None and not self._skill_understood(blend[0], notes, "keeping the blend as it was"):
            blend = None
        if task_command == "" and "skill" not in self.policies:
            raise PadlError("no skill policy is loaded to perform a skill command alone")
        skill_texts = [t for t in (skill_command, blend[0] if blend else None) if t and t not in self._latents]
        if task_command == "":
            self.task_command = ""
        elif task_command is not None:
            self.parser.prefetch(task_command, self.space.text_encoder, skill_texts)
            parsed = self.parser.parse(task_command)
            if parsed.refusal == "unknown_skill":  # a skill alone that no clip is like: nothing changes
                notes.append(f"{parsed.reason}; keeping the commands as they were")
                task_command = None
            elif not parsed.understood:
                raise PadlError(f"not understood: {task_command!r}: {parsed.reason}")
            elif parsed.task not in self.policies:
                raise PadlError(f"no {parsed.task} policy is loaded for {task_command!r}")
            else:
                if parsed.skill_reason is not None:
                    manner = skill_command or self.skill_command or DEFAULT_SKILL
                    notes.append(f"{parsed.skill_reason}; keeping the skill {manner!r}")
                self.task_command = task_command
        if task_command is not None:
            self._fresh = True  # a new (or repeated) task command: a mirrored policy decides its side afresh
            if self.router is not None:
                self.router.reset()  # ... and is routed from where the character is now
        if skill_command is not None:
            self.skill_command = skill_command
        if blend is not None:
            self.blend = blend
        return notes

    def _skill_understood(self, text: str, notes: list[str], kept: str) -> bool:
        """Whether the parser's skill check (if any) understands a skill command; if not, the
        reason and what is kept go into `notes`."""
        reading = self.parser.skills.read(text) if self.parser.skills is not None else None
        if reading is None or reading.understood:
            return True
        notes.append(f"{reading.reason}; {kept}")
        return False

    @property
    def ready(self) -> bool:
        """Whether there is anything to do: a task command, or a skill command for the skill policy."""
        return bool(self.task_command) or (bool(self.skill_command) and "skill" in self.policies)

    def skill_latent(self, command: str) -> Tensor:
        if command not in self._latents:
            self._latents[command] = self.space.encode_text([command])[0].float()
        return self._latents[command]

    def current(self) -> tuple[str, str, str, Tensor]:
        """Task, object (None for the skill task), skill text and z for the current commands
        (`skill_is_default` then says whether the skill is DEFAULT_SKILL, neither command naming one)."""
        default = False
        if not self.task_command:
            if not self.skill_command:
                raise PadlError("no command yet")
            task, obj, skill = "skill", None, self.skill_command
        else:
            parsed = self.parser.parse(self.task_command)
            if parsed.task == "skill":  # the task command is a skill alone ("do a cartwheel")
                task, obj, skill = "skill", None, parsed.skill
            else:
                task, obj, skill = parsed.task, parsed.object, self.skill_command or parsed.skill or DEFAULT_SKILL
                default = not self.skill_command and not parsed.skill
        self.skill_is_default = default
        z = self.skill_latent(skill)
        if self.blend is not None:
            other, weight = self.blend
            z = slerp(z, self.skill_latent(other), weight)
            skill = f"{skill} ~ {other} ({weight:g})"
        return task, obj, skill, z

    def route(self, task: str, obj: str | None, state: SimState) -> dict[int, tuple[float, float]]:
        """Row -> the waypoint each character heads for first (none: straight to the target)."""
        self.last_detour = None
        if self.router is None or task not in ("location", "strike") or obj is None:
            return {}
        names, k = self.sim.object_names, self.sim.object_names.index(obj)
        points = {}
        for row in range(state.root_pos.shape[0]):
            xy = [tuple(map(float, p[:2])) for p in state.object_pos[row]]
            obstacles = [Obstacle(n, c, r) for n, c, r in zip(names, xy, self._radii)]
            start = tuple(map(float, state.root_pos[row, :2]))
            point = self.router.aim(row, start, obj, xy[k], obstacles, self.approach_m.get(task, 0.0))
            if point is not None:
                points[row] = point
        self.last_detour = self.router.detour(0, obj)
        return points

    @torch.no_grad()
    def first_action(self, state: SimState | None = None) -> tuple[str, str, str, Tensor]:
        """Task, object, skill and the chosen policy's action (N, 31) in `state` (default: now);
        a location or strike policy is aimed at a waypoint past a block in its way (`route`), and a
        policy whose config says so acts through the character's mirror for targets on that side
        (`padl.rl.mirror_act`)."""
        task, obj, skill, z = self.current()
        state = self.sim.get_state() if state is None else state
        k = None if obj is None else self.sim.object_names.index(obj)
        n = state.root_pos.shape[0]
        self.last_waypoints = self.route(task, obj, state)
        aim = aimed_at(state, k, self.last_waypoints) if self.last_waypoints else state
        obs = torch.cat((observe_state(state, self.obs_indices), task_goal(task, aim, k), z.expand(n, -1)), dim=-1)
        fresh = torch.full((n,), self._fresh, dtype=torch.bool)
        self._fresh = False
        return task, obj, skill, self.policies[task].act_on(obs, state, fresh)

    @torch.no_grad()
    def step(self) -> ControlStep:
        """One control step; an environment the physics engine restarted stands up again at
        its position (MuJoCo's restart would otherwise leave it at the origin)."""
        before = self.sim.get_state()
        task, obj, skill, actions = self.first_action(before)
        targets = action_to_pd_targets(actions, self._mappings[task])
        self.sim.step(targets)
        state = self.sim.get_state()
        if state.unstable is not None and state.unstable.any():
            ids = state.unstable.nonzero()[:, 0]
            qpos = torch.as_tensor(default_qpos(), dtype=torch.float64).repeat(len(ids), 1)
            qpos[:, :2] = before.root_pos[ids, :2].double()
            self.sim.reset(ids, qpos, torch.zeros(len(ids), QPOS_SIZE - 1, dtype=torch.float64),
                           torch.cat((before.object_pos[ids], before.object_quat[ids]), dim=-1).double(),
                           torch.zeros(len(ids), self.sim.num_objects, 6, dtype=torch.float64))
            state = self.sim.get_state()
        return ControlStep(task, obj, skill, actions, targets, state, dict(self.last_waypoints), self.last_detour)
