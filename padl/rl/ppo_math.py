"""PPO pieces as pure functions: the per-step reward, GAE and the clipped losses."""

from __future__ import annotations

import torch
from torch import Tensor


def step_reward(skill: Tensor, task: Tensor, task_weight: float, track: Tensor, track_weight: float,
                fell: Tensor, unstable: Tensor, alive_bonus: float = 0.0) -> Tensor:
    """r = r_skill + lambda r_task + w_track r_track + alive_bonus on every step that did not fall;
    0 on a step the physics engine restarted (it describes MuJoCo's default state, not the
    policy's motion). All (T, N); fell and unstable bool."""
    reward = skill + task_weight * task + track_weight * track + alive_bonus * (~fell).to(skill.dtype)
    return reward * (~unstable).to(skill.dtype)


def compute_gae(rewards: Tensor, values: Tensor, dones: Tensor, next_values: Tensor,
                gamma: float = 0.99, lam: float = 0.95) -> tuple[Tensor, Tensor]:
    """Generalised advantage estimation over a rollout.

    rewards, values, dones (T, N); next_values (T, N) = V(s_{t+1}) (the value of the state
    after step t, before any reset). dones[t] = 1 ends the episode at step t: no bootstrap
    from next_values[t] and no advantage flows back across it.
    Returns advantages (T, N) and returns = advantages + values.
    """
    t_len = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[0])
    for t in reversed(range(t_len)):
        not_done = 1.0 - dones[t].to(rewards.dtype)
        delta = rewards[t] + gamma * next_values[t] * not_done - values[t]
        running = delta + gamma * lam * not_done * running
        adv[t] = running
    return adv, adv + values


def ppo_policy_loss(log_prob: Tensor, old_log_prob: Tensor, advantages: Tensor, clip: float) -> Tensor:
    """Clipped surrogate: -E[min(r A, clip(r, 1 - e, 1 + e) A)], r = exp(logp - logp_old)."""
    ratio = torch.exp(log_prob - old_log_prob)
    return -torch.minimum(ratio * advantages, torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages).mean()


def value_loss(values: Tensor, returns: Tensor) -> Tensor:
    return 0.5 * ((values - returns) ** 2).mean()
