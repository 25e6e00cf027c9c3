"""The PADL task environment: pi(a | s, g, z) on `padl.sim`, for every task.

Observation = character observation (140) + task goal + skill latent z. Each
episode an environment draws a clip (by dataset weight); z is that clip's
motion latent, the clip supplies the discriminator's positives, and (with
probability `rsi_prob`) the episode starts from a random state of it
(reference-state initialisation); otherwise from the standing pose. Episodes end
on a fall (a non-foot body on the floor, or the pelvis below `fall_height`) or
when the physics engine restarted the environment after an instability, and are
truncated after `episode_s` seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.character.observation import heading_planar_velocity, observation_indices, observation_size, observe_state
from padl.character.rotations import heading_angle
from padl.env.actions import action_to_pd_targets, make_action_mapping
from padl.env.humanoid_env import compute_fallen, non_foot_mask, state_faulted
from padl.env.tasks.tasks import SkillTask, Task, TaskConfig, make_task
from padl.motion.library import MotionLibrary
from padl.sim.base import SimState, Simulator


@dataclass
class EnvConfig:
    """Episodes and falls (`env:` in a recipe). The defaults are the rules measured to learn
    faster on a CPU budget; the `paper` recipe holds the paper's (docs/training.md)."""

    episode_s: float = 10.0  # episode length before truncation (s)
    rsi_prob: float = 0.9  # share of episodes started from a random state of their clip, else standing
    fall_height: float = 0.3  # pelvis below this (m) ends the episode
    fall_on_contact: bool = True  # a non-foot body touching the floor ends the episode
    # None: any non-foot contact is a fall (the paper); a height (m): only while some non-foot
    # body's origin is below it (ASE's rule: a sword or hand brushing the floor is no fall)
    fall_contact_height: float | None = 0.15
    # lower the pelvis threshold for clips whose reference goes lower (crawl, roll, get-ups)
    # to min(fall_height, the clip's lowest pelvis height - clip_fall_margin)
    clip_fall_height: bool = True
    clip_fall_margin: float = 0.1  # m, see clip_fall_height
    # action 0 -> "default_pose" (straight elbows and knees) or "mid_range" of each 1-DoF joint (the paper)
    action_offset: str = "default_pose"


@dataclass
class TrackingConfig:
    """A DeepMimic-style tracking reward beside the discriminator's, for episodes started from a
    reference state: exp(-scale * sum over hinges (q - q_clip)^2), a `root_vel_weight` share of
    it paid instead for the root's ground velocity against the clip's (heading frames),
    exp(-root_vel_scale |v - v_clip|^2). Its weight falls linearly from `weight` to 0 over
    `anneal_samples`; weight 0 = off (the paper)."""

    weight: float = 0.0  # the reward's weight at the run's start
    anneal_samples: int = 2_000_000  # training samples over which the weight falls to 0
    scale: float = 2.0  # 1/rad^2, pose term
    root_vel_weight: float = 0.0  # share of the reward paid for the root velocity
    root_vel_scale: float = 2.0  # s^2/m^2, velocity term


@dataclass
class EnvStep:
    obs: Tensor  # (N, obs_size) next policy input (after resets)
    pre_reset_obs: Tensor  # (N, obs_size) policy input of the state the step reached
    char_obs_prev: Tensor  # (N, 140) s
    char_obs_next: Tensor  # (N, 140) s' before any reset
    clips: Tensor  # (N,) clip of each environment during this step
    latents: Tensor  # (N, D) the clip's z during this step (the discriminator's; the policy's is obs[:, -D:])
    terminated: Tensor  # (N,) bool: fell, the task ended the episode, or the physics restarted
    fell: Tensor  # (N,) bool: fell
    truncated: Tensor  # (N,) bool: reached the episode length
    task_reward: Tensor  # (N,) r_task of the state the step reached
    success: Tensor  # (N,) bool: the task's success test on that state
    state: SimState  # before resets
    unstable: Tensor  # (N,) bool: a physics fault (`state_faulted`): the environment was reset, its step is void
    track_reward: Tensor  # (N,) DeepMimic-style pose tracking reward (0 when not computed or no reference)


class TaskEnv:
    def __init__(self, sim: Simulator, library: MotionLibrary, clip_latents: Tensor,
                 config: EnvConfig | None = None, generator: torch.Generator | None = None,
                 task: Task | None = None, tracking: TrackingConfig | None = None):
        if clip_latents.shape[0] != library.num_clips:
            raise ValueError("one latent per library clip is needed")
        self.sim, self.library, self.config = sim, library, config or EnvConfig()
        self.tracking = tracking or TrackingConfig()
        self.generator = generator or torch.Generator().manual_seed(0)
        self.clip_latents = clip_latents.float()
        self.num_envs = sim.num_envs
        self.actions = make_action_mapping(sim.layout, self.config.action_offset)
        self.action_size = self.actions.size
        self.obs_indices = observation_indices(sim.layout)
        self.char_obs_size = observation_size(self.obs_indices, sim.layout.num_dofs)
        self.latent_dim = int(clip_latents.shape[1])
        self.task = task or SkillTask(sim.num_envs, generator=self.generator)
        if sim.num_objects < self.task.num_blocks:
            raise ValueError(f"the {self.task.name} task needs {self.task.num_blocks} block(s) in the scene")
        self.goal_dim = self.task.goal_dim
        self.obs_size = self.char_obs_size + self.goal_dim + self.latent_dim
        self.max_steps = max(1, round(self.config.episode_s / sim.control_dt))
        self._non_foot = non_foot_mask(sim.layout)
        clip_low = library.min_root_height.float() - self.config.clip_fall_margin
        self._clip_fall_height = (clip_low.clamp(max=self.config.fall_height) if self.config.clip_fall_height
                                  else torch.full_like(clip_low, self.config.fall_height))
        self.clips = torch.zeros(self.num_envs, dtype=torch.long)
        self.steps = torch.zeros(self.num_envs, dtype=torch.long)
        self._standing = torch.as_tensor(default_qpos(), dtype=torch.float64)
        self._char_obs = torch.zeros(self.num_envs, self.char_obs_size)
        self.ref_start = torch.zeros(self.num_envs, dtype=torch.float64)  # clip time the episode started at
        self.tracked = torch.zeros(self.num_envs, dtype=torch.bool)  # started from the clip (RSI)
        self.compute_tracking = self.tracking.weight > 0  # only a run that weights it pays for it
        self.physics_s = 0.0  # wall seconds spent in the simulator's step so far (training's phase timing)

    def tracking_reward(self, state: SimState, clips: Tensor, steps: Tensor) -> Tensor:
        """(N,) the tracking reward (TrackingConfig) against the clip's pose and root velocity at
        the episode's phase (looping clips wrap); 0 for episodes not started from the clip and,
        for clips that do not loop, once the phase is past the clip's end (nothing to track)."""
        cfg = self.tracking
        t, inside = self.library.phase(clips, self.ref_start + steps.double() * self.sim.control_dt)
        ref = self.library.state(clips, t)
        err = (state.dof_pos - ref.qpos[:, 7:].float()).square().sum(dim=-1)
        reward = torch.exp(-cfg.scale * err)
        if cfg.root_vel_weight > 0:
            v = heading_planar_velocity(state.root_quat.float(), state.root_lin_vel.float())
            v_ref = heading_planar_velocity(ref.qpos[:, 3:7].float(), ref.root_lin_vel.float())
            vel = torch.exp(-cfg.root_vel_scale * (v - v_ref).square().sum(dim=-1))
            reward = (1 - cfg.root_vel_weight) * reward + cfg.root_vel_weight * vel
        return reward * (self.tracked & inside).float()

    def fallen(self, state: SimState, clips: Tensor) -> Tensor:
        """(N,) bool: the episode-ending fall test of `state` for environments playing `clips`."""
        return compute_fallen(state.root_pos[:, 2], state.body_contact, self._non_foot,
                              self._clip_fall_height[clips], self.config.fall_on_contact,
                              state.body_pos[..., 2], self.config.fall_contact_height)

    def _policy_obs(self, char_obs: Tensor, state: SimState) -> Tensor:
        return torch.cat((char_obs, self.task.goal_features(state), self.clip_latents[self.clips]), dim=-1)

    def _reset_envs(self, ids: Tensor) -> None:
        m = ids.numel()
        if m == 0:
            return
        clips = self.library.sample_clips(m, self.generator)
        _, times, ref = self.library.reference_state_init(m, self.generator, clips)
        rsi = torch.rand(m, generator=self.generator) < self.config.rsi_prob
        qpos = torch.where(rsi[:, None], ref.qpos, self._standing.expand(m, QPOS_SIZE))
        qvel = torch.where(rsi[:, None], ref.qvel, torch.zeros_like(ref.qvel))
        blocks = self.task.reset(ids, qpos[:, :2], heading_angle(qpos[:, 3:7]))
        self.sim.reset(ids, qpos, qvel, *(blocks or ()))
        self.clips[ids] = clips
        self.steps[ids] = 0
        self.ref_start[ids] = times
        self.tracked[ids] = rsi

    def state_dict(self) -> dict:
        """Everything an exact resume needs of the environments: the random stream, the physics
        state, and each environment's episode (clip, step, start time, reference start, the task's
        goals)."""
        return {"rng": self.generator.get_state(), "physics": torch.from_numpy(self.sim.save_physics_state()),
                "clips": self.clips.clone(), "steps": self.steps.clone(), "char_obs": self._char_obs.clone(),
                "ref_start": self.ref_start.clone(), "tracked": self.tracked.clone(),
                "task": {k: v.clone() for k, v in self.task.episode_state().items()}}

    def load_state_dict(self, state: dict) -> None:
        """Restore `state_dict()`'s state into environments of the same number and task."""
        self.generator.set_state(state["rng"])
        self.sim.restore_physics_state(state["physics"].numpy())
        for key in ("clips", "steps", "ref_start", "tracked"):
            getattr(self, key).copy_(state[key])
        self._char_obs = state["char_obs"].clone()
        self.task.load_episode_state(state["task"])

    @property
    def obs_device(self) -> torch.device:
        """Where the environments' tensors (observations, rewards, actions in) live: the CPU for
        the mujoco_cpu backend."""
        return torch.device("cpu")

    def reset(self) -> Tensor:
        self._reset_envs(torch.arange(self.num_envs))
        state = self.sim.get_state()
        self._char_obs = observe_state(state, self.obs_indices)
        return self._policy_obs(self._char_obs, state)

    def observation(self) -> Tensor:
        """(N, obs_size) the policy's observation of the current state, e.g. after a task's goal
        was changed by hand (step and reset return it otherwise)."""
        return self._policy_obs(self._char_obs, self.sim.get_state())

    @torch.no_grad()
    def step(self, actions: Tensor) -> EnvStep:
        prev_obs, clips, latents = self._char_obs, self.clips.clone(), self.clip_latents[self.clips]
        targets = action_to_pd_targets(actions, self.actions)
        t0 = time.perf_counter()
        self.sim.step(targets)
        self.physics_s += time.perf_counter() - t0
        state = self.sim.get_state()
        next_obs = observe_state(state, self.obs_indices)
        self.steps += 1
        fell = self.fallen(state, clips)
        unstable = state_faulted(state, next_obs)
        void = bool(unstable.any())  # void steps: nothing non-finite may leave them (the rows are masked downstream)
        if void:
            next_obs = torch.where(unstable[:, None], torch.zeros_like(next_obs), next_obs)
            fell = fell & ~unstable
        terminated = fell | self.task.terminate(state) | unstable
        truncated = (self.steps >= self.max_steps) & ~terminated
        task_reward, success = self.task.reward(state), self.task.success(state)
        track = (self.tracking_reward(state, clips, self.steps) if self.compute_tracking
                 else torch.zeros_like(task_reward))
        pre_reset = self._policy_obs(next_obs, state)
        if void:
            task_reward = torch.where(unstable, torch.zeros_like(task_reward), task_reward)
            track = torch.where(unstable, torch.zeros_like(track), track)
            success = success & ~unstable
            pre_reset = torch.where(unstable[:, None], torch.zeros_like(pre_reset), pre_reset)
        done = terminated | truncated
        obs, char_obs = pre_reset, next_obs
        if done.any():
            self._reset_envs(done.nonzero()[:, 0])
            after = self.sim.get_state()
            char_obs = observe_state(after, self.obs_indices)
            obs = self._policy_obs(char_obs, after)
        self._char_obs = char_obs
        return EnvStep(obs, pre_reset, prev_obs, next_obs, clips, latents, terminated, fell, truncated,
                         task_reward, success, state, unstable, track)


def make_env(library: MotionLibrary, latents: Tensor, *, task: str = "skill", num_envs: int = 64, seed: int = 0,
             env: EnvConfig | None = None, goal: TaskConfig | None = None, tracking: TrackingConfig | None = None,
             clip_weights: dict[str, float] | None = None, threads: int = 0,
             backend: str = "mujoco_cpu", physics: dict | None = None) -> tuple[Simulator, "TaskEnv"]:
    """The simulator (with a target block when the task needs one; `threads` stepping threads,
    0 = one per core) and the task environment on it, `library` reweighted by `clip_weights`
    (clip id -> weight, "*" for the others), on the physics `backend` (`padl.sim.BACKENDS`) with
    `physics`' other `padl.sim.SimConfig` fields (precision, buffer sizes).
    -> (sim, env); close `sim` when done."""
    from padl.sim import BlockConfig, SceneConfig, SimConfig, make_simulator

    generator = torch.Generator().manual_seed(seed)
    task_obj = make_task(task, num_envs, goal, generator=generator)
    if clip_weights is not None:
        library.reweight(clip_weights)
    scene = SceneConfig(blocks=[BlockConfig("red", (3.0, 0.0))] * task_obj.num_blocks)
    sim = make_simulator(SimConfig(backend=backend, num_envs=num_envs, threads=threads, **(physics or {})), scene)
    try:
        return sim, TaskEnv(sim, library, latents, env, generator, task_obj, tracking)
    except BaseException:
        sim.close()
        raise
