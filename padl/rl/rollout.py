"""Collecting a batch: `horizon` control steps of every environment, then the values, skill
rewards, step rewards and GAE over it."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import torch
from torch import Tensor

from padl.rl.discriminator import skill_reward
from padl.rl.ppo_math import compute_gae, step_reward
from padl.rl.threads import torch_threads

if TYPE_CHECKING:
    from padl.rl.trainer import Trainer

STEP_KEYS = ("obs", "raw_obs", "next_raw_obs", "actions", "logp", "s", "s2", "z", "clips", "terminated", "truncated",
             "task_reward", "track_reward", "fell", "unstable")


@torch.no_grad()
def collect_rollout(t: Trainer) -> dict[str, Tensor]:
    """`horizon` steps of every environment with the policy (torch on one thread: the simulator's
    threads own the cores), then, with torch on `update_threads`, `finish_rollout`. The
    observation normaliser is fixed during the steps (the policy and values see the statistics of
    the rollouts before this one, as rl_games/ASE, whose normaliser moves only while training)
    and takes in this rollout's observations at its end."""
    env = t.env
    t0, physics0 = time.perf_counter(), env.physics_s
    env_device = env.obs_device
    env.task.training_samples = t.samples  # the task's curriculum, if any
    buf: dict[str, list[Tensor]] = {k: [] for k in STEP_KEYS}
    seeded = bool(t.obs_norm.count == 0)
    if seeded:  # a fresh run: its first observations set the statistics (and are not folded in again)
        t.obs_norm.update(t.obs, t.gather)
    restarts = 0
    with torch_threads(1):
        for _ in range(t.cfg.ppo.horizon):
            x = t.obs_norm(t.obs)
            dist = t.policy.distribution(x)
            actions = dist.sample()
            step = env.step(actions.to(env_device))
            for key, value in (("obs", x), ("raw_obs", t.obs), ("next_raw_obs", step.pre_reset_obs),
                               ("actions", actions), ("logp", dist.log_prob(actions).sum(-1)),
                               ("s", step.char_obs_prev), ("s2", step.char_obs_next), ("z", step.latents),
                               ("clips", step.clips), ("terminated", step.terminated), ("truncated", step.truncated),
                               ("task_reward", step.task_reward), ("track_reward", step.track_reward),
                               ("fell", step.fell), ("unstable", step.unstable)):
                buf[key].append(value)
            restarts += int(step.unstable.sum())
            t.episode_len += 1
            ended = step.terminated | step.truncated
            t.finished_lengths = (t.finished_lengths + t.episode_len[ended].tolist())[-1000:]
            t.episode_len[ended] = 0
            t.obs = step.obs.to(t.device)
    with torch_threads(t.update_threads):
        batch = finish_rollout(t, {k: torch.stack(v).to(t.device) for k, v in buf.items()}, restarts, seeded)
    t.times.physics += env.physics_s - physics0
    t.times.rollout += time.perf_counter() - t0
    return batch


def finish_rollout(t: Trainer, out: dict[str, Tensor], restarts: int, seeded: bool = False) -> dict[str, Tensor]:
    """Values V(s) and V(s') in one pass (the normaliser's statistics of the steps), then the
    normaliser update, skill rewards, the step rewards and GAE. `seeded`: the normaliser already
    holds the first step's observations (a fresh run's first rollout). -> the flat batch."""
    h = t.cfg.ppo.horizon
    flat = lambda x: x.reshape(-1, *x.shape[2:])  # noqa: E731
    x, raw = flat(out["obs"]), flat(out["raw_obs"])
    void = flat(out["unstable"])  # physics faults: their transitions reach no normaliser, PPO or discriminator
    values = t.value(torch.cat((x, t.obs_norm(flat(out["next_raw_obs"]))))).view(2, h, -1)
    seen = slice(t.env.num_envs if seeded else 0, None)
    t.obs_norm.update(raw[seen][~void[seen]] if void.any() else raw[seen], t.gather)
    s, s2, z = flat(out["s"]), flat(out["s2"]), flat(out["z"])
    t.disc_norm.update(s[~void] if void.any() else s, t.gather)
    r_skill = skill_reward(t.disc(t.disc_norm(s), t.disc_norm(s2), z)).view(h, -1)
    t.last_track_weight = t.track_weight()
    reward = step_reward(r_skill, out["task_reward"], t.task_weight, out["track_reward"], t.last_track_weight,
                         out["fell"], out["unstable"], t.cfg.reward.alive_bonus)
    adv, ret = compute_gae(reward, values[0], values[1], terminated=out["terminated"], truncated=out["truncated"],
                           gamma=t.cfg.ppo.gamma, lam=t.cfg.ppo.lam)
    t.samples += x.shape[0] * t.ranks.world_size  # every rank collected as many
    rows = {"obs": x, "actions": flat(out["actions"]), "logp": flat(out["logp"]), "adv": flat(adv), "ret": flat(ret),
            "s": s, "s2": s2, "z": z, "clips": flat(out["clips"]), "raw_obs": raw}
    if void.any():
        rows = {k: v[~void] for k, v in rows.items()}
    return {**rows, "reward": r_skill, "task_reward": out["task_reward"], "track_reward": out["track_reward"],
            "physics_restarts": restarts}
