"""PPO pieces as pure functions: the per-step reward, GAE and the clipped losses."""

from __future__ import annotations

import torch
from torch import Tensor


def step_reward(skill: Tensor, task: Tensor, task_weight: float, track: Tensor, track_weight: float,
                fell: Tensor, unstable: Tensor, alive_bonus: float = 0.0) -> Tensor:
    """r = r_skill + lambda r_task + w_track r_track + alive_bonus on every step that did not fall;
    0 on a void step (a physics fault: its state is MuJoCo's restart, or broken, not the policy's
    motion; 0 even where a broken state made the other terms NaN). All (T, N); fell and unstable bool."""
    reward = skill + task_weight * task + track_weight * track + alive_bonus * (~fell).to(skill.dtype)
    return torch.where(unstable, torch.zeros_like(reward), reward)


def compute_gae(rewards: Tensor, values: Tensor, next_values: Tensor, *, terminated: Tensor, truncated: Tensor,
                gamma: float = 0.99, lam: float = 0.95) -> tuple[Tensor, Tensor]:
    """Generalised advantage estimation over a rollout.

    All (T, N). next_values[t] = V(s_{t+1}), the value of the state step t reached, before
    any reset. terminated[t]: the episode ended at step t for good (a fall): no bootstrap and
    the trace is cut. truncated[t]: the episode was cut off by its time limit: the step
    bootstraps from next_values[t] (the task would have gone on), but the trace is cut all the
    same, since step t + 1 belongs to the next episode. An episode still running at the
    rollout's end bootstraps from next_values[T - 1].
    Returns advantages (T, N) and returns = advantages + values.
    """
    t_len = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[0])
    for t in reversed(range(t_len)):
        alive = 1.0 - terminated[t].to(rewards.dtype)
        cont = alive * (1.0 - truncated[t].to(rewards.dtype))
        delta = rewards[t] + gamma * next_values[t] * alive - values[t]
        running = delta + gamma * lam * cont * running
        adv[t] = running
    return adv, adv + values


def ppo_policy_loss(log_prob: Tensor, old_log_prob: Tensor, advantages: Tensor, clip: float) -> Tensor:
    """Clipped surrogate: -E[min(r A, clip(r, 1 - e, 1 + e) A)], r = exp(logp - logp_old)."""
    ratio = torch.exp(log_prob - old_log_prob)
    return -torch.minimum(ratio * advantages, torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages).mean()


def value_loss(values: Tensor, returns: Tensor) -> Tensor:
    return 0.5 * ((values - returns) ** 2).mean()
