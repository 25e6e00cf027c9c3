"""The PADL environment: pi(a | s, g, z) on `padl.sim`.

Observation = character observation (140) + task goal + skill latent z. Each
episode an environment draws a clip (by dataset weight); z is that clip's
motion latent, the clip supplies the discriminator's positives, and (with
probability `rsi_prob`) the episode starts from a random state of it
(reference-state initialisation); otherwise from the standing pose. With `latent_noise` the
policy sees a perturbed z (the discriminator the clip's). Episodes end
on a fall (a non-foot body on the floor, or the pelvis below `fall_height`) or
when the physics engine restarted the environment after an instability, and are
truncated after `episode_s` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.character.rotations import heading_angle
from padl.env.actions import action_to_pd_targets, make_action_mapping
from padl.env.humanoid_env import compute_fallen, non_foot_mask, physics_restarted
from padl.env.observations import heading_planar_velocity, observation_indices, observation_size, observe_state
from padl.env.tasks.rewards import velocity_toward
from padl.env.tasks.tasks import SkillTask
from padl.errors import PadlError
from padl.motion.library import MotionLibrary
from padl.sim.base import Simulator, SimState


@dataclass
class SkillEnvConfig:
    """`paper_env_config()` gives the issue's / paper's choices; the defaults are the
    sample-efficiency switches measured on this CPU (docs/training.md)."""

    episode_s: float = 10.0
    rsi_prob: float = 0.9
    fall_height: float = 0.3
    fall_on_contact: bool = True
    # None: any non-foot body touching the floor is a fall; a height (m): only while some
    # non-foot body's origin is below it (ASE's rule: a sword or hand brushing the floor is no fall)
    fall_contact_height: float | None = 0.15
    # lower the pelvis threshold for clips whose reference goes lower (crawl, roll, get-ups):
    # min(fall_height, the clip's lowest pelvis height - clip_fall_margin)
    clip_fall_height: bool = True
    clip_fall_margin: float = 0.1
    # action 0 -> "default_pose" (straight elbows and knees) or "mid_range" of each 1-DoF joint
    action_offset: str = "default_pose"
    # DeepMimic-style tracking reward of episodes started from a reference state:
    # exp(-track_scale * sum over hinges of (angle - the clip's angle at the episode's phase)^2);
    # computed only when the trainer gives it a weight (PPOConfig.track_weight)
    track_scale: float = 2.0
    # share of that reward given instead to the root's ground velocity in the character's own
    # heading frame against the clip's in the clip's heading frame, exp(-track_root_vel_scale
    # * |v - v_ref|^2) (m/s): pays for moving at the clip's speed and direction even where the
    # heading drifted from the clip's; 0 = pose only
    track_root_vel_weight: float = 0.0
    track_root_vel_scale: float = 2.0
    # block tasks (location, strike): the velocity reference is instead the clip's ground speed
    # pointed at the target block (world frame), so the share pays for walking to the block at
    # the clip's pace; false = the clip's own direction (the skill and facing tasks always)
    track_root_vel_toward_goal: bool = False
    # the policy's z per episode = normalise(z_clip + latent_noise * e / sqrt(D)), e ~ N(0, I):
    # a policy that also meets z near its clips' (a skill command's text latent lands between
    # clips); the discriminator keeps the clip's own z, and so does the reference-action warm-up
    # (ppo.bc_epochs). 0 = the clip's z (the paper)
    latent_noise: float = 0.0

    def __post_init__(self):
        if not 0 <= self.latent_noise < float("inf"):  # NaN too
            raise PadlError(f"env.latent_noise must be finite and >= 0, got {self.latent_noise}")


def perturb_latents(z: Tensor, e: Tensor, scale: float) -> Tensor:
    """normalise(z + scale * e / sqrt(D)) row by row: for e ~ N(0, I) the perturbation's length
    is about `scale`, so the cosine to z is about 1 / sqrt(1 + scale^2)."""
    return torch.nn.functional.normalize(z + scale * e / z.shape[-1] ** 0.5, dim=-1)


def paper_env_config() -> SkillEnvConfig:
    return SkillEnvConfig(fall_contact_height=None, clip_fall_height=False, action_offset="mid_range")


@dataclass
class SkillStep:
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
    unstable: Tensor  # (N,) bool: the physics engine restarted the environment
    track_reward: Tensor  # (N,) DeepMimic-style pose tracking reward (0 when not computed or no reference)


class SkillEnv:
    def __init__(self, sim: Simulator, library: MotionLibrary, clip_latents: Tensor,
                 config: SkillEnvConfig | None = None, generator: torch.Generator | None = None,
                 task: SkillTask | None = None):
        if clip_latents.shape[0] != library.num_clips:
            raise ValueError("one latent per library clip is needed")
        self.sim, self.library, self.config = sim, library, config or SkillEnvConfig()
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
        self.obs_latents = self.clip_latents[self.clips]  # (N, D) the z the policy sees this episode
        self.steps = torch.zeros(self.num_envs, dtype=torch.long)
        self._standing = torch.as_tensor(default_qpos(), dtype=torch.float64)
        self._char_obs = torch.zeros(self.num_envs, self.char_obs_size)
        self.ref_start = torch.zeros(self.num_envs, dtype=torch.float64)  # clip time the episode started at
        self.tracked = torch.zeros(self.num_envs, dtype=torch.bool)  # started from the clip (RSI)
        self.compute_tracking = False  # set by a trainer that weights the tracking reward

    def tracking_reward(self, state: SimState, clips: Tensor, steps: Tensor) -> Tensor:
        """(N,) exp(-track_scale * sum (q - q_ref)^2) over the hinges, q_ref the clip's pose at
        the episode's phase (looping clips wrap), blended with the root-velocity term by
        `track_root_vel_weight`; 0 for episodes not started from the clip and, for clips that
        do not loop, once the phase is past the clip's end (nothing to track)."""
        cfg = self.config
        t, inside = self.library.phase(clips, self.ref_start + steps.double() * self.sim.control_dt)
        ref = self.library.state(clips, t)
        err = (state.dof_pos - ref.qpos[:, 7:].float()).square().sum(dim=-1)
        reward = torch.exp(-cfg.track_scale * err)
        if cfg.track_root_vel_weight > 0:
            if cfg.track_root_vel_toward_goal and self.task.num_blocks > 0:
                v = state.root_lin_vel[:, :2].float()
                clip_speed = ref.root_lin_vel[:, :2].float().norm(dim=-1)
                v_ref = velocity_toward(clip_speed, state.root_pos[:, :2], state.object_pos[:, 0, :2])
            else:
                v = heading_planar_velocity(state.root_quat.float(), state.root_lin_vel.float())
                v_ref = heading_planar_velocity(ref.qpos[:, 3:7].float(), ref.root_lin_vel.float())
            vel = torch.exp(-cfg.track_root_vel_scale * (v - v_ref).square().sum(dim=-1))
            reward = (1 - cfg.track_root_vel_weight) * reward + cfg.track_root_vel_weight * vel
        return reward * (self.tracked & inside).float()

    def fallen(self, state: SimState, clips: Tensor) -> Tensor:
        """(N,) bool: the episode-ending fall test of `state` for environments playing `clips`."""
        return compute_fallen(state.root_pos[:, 2], state.body_contact, self._non_foot,
                              self._clip_fall_height[clips], self.config.fall_on_contact,
                              state.body_pos[..., 2], self.config.fall_contact_height)

    def _policy_obs(self, char_obs: Tensor, state: SimState) -> Tensor:
        return torch.cat((char_obs, self.task.goal_features(state), self.obs_latents), dim=-1)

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
        self.obs_latents[ids] = self.episode_latents(clips)
        self.steps[ids] = 0
        self.ref_start[ids] = times
        self.tracked[ids] = rsi

    def episode_latents(self, clips: Tensor) -> Tensor:
        """(M, D) the z the policy sees in new episodes of `clips`: the clips' latents, perturbed
        and renormalised when `latent_noise` > 0 (only then does it draw from the generator)."""
        z = self.clip_latents[clips]
        if self.config.latent_noise > 0:
            e = torch.randn(z.shape, generator=self.generator)
            z = perturb_latents(z, e, self.config.latent_noise)
        return z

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
    def step(self, actions: Tensor) -> SkillStep:
        prev_obs, clips, latents = self._char_obs, self.clips.clone(), self.clip_latents[self.clips]
        self.sim.step(action_to_pd_targets(actions, self.actions))
        state = self.sim.get_state()
        next_obs = observe_state(state, self.obs_indices)
        self.steps += 1
        fell = self.fallen(state, clips)
        unstable = physics_restarted(state)
        terminated = fell | self.task.terminate(state) | unstable
        truncated = (self.steps >= self.max_steps) & ~terminated
        task_reward, success = self.task.reward(state), self.task.success(state)
        track = (self.tracking_reward(state, clips, self.steps) if self.compute_tracking
                 else torch.zeros_like(task_reward))
        pre_reset = self._policy_obs(next_obs, state)
        done = terminated | truncated
        obs, char_obs = pre_reset, next_obs
        if done.any():
            self._reset_envs(done.nonzero()[:, 0])
            after = self.sim.get_state()
            char_obs = observe_state(after, self.obs_indices)
            obs = self._policy_obs(char_obs, after)
        self._char_obs = char_obs
        return SkillStep(obs, pre_reset, prev_obs, next_obs, clips, latents, terminated, fell, truncated,
                         task_reward, success, state, unstable, track)
