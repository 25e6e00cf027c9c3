"""Warm starts: a new run's networks from another run's (e.g. a task policy from the skill policy)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from padl.env.tasks.tasks import TASKS
from padl.errors import PadlError

if TYPE_CHECKING:
    from padl.rl.trainer import Trainer


def warm_start(t: Trainer, tensors: dict, source_task: str | None = None) -> None:
    """Start from another run's networks (e.g. a task policy from the skill policy):
    layers are copied; the first layers' goal inputs that are not carried over (the
    source may not have them) start at zero, their normaliser statistics at this run's
    first observations, so the warm-started policy first acts like the source. Between tasks
    whose goals both hold the target's ground position (`target_xy_dims`: location and
    strike), given the source's task name, those two inputs' weights and statistics are
    carried over (a strike policy from a location policy keeps its steering); a facing
    policy from a block task reads its direction as a block `goal.direction_block_m` away. A slim export
    (`padl.rl.export`: policy and normaliser only) leaves the value network and the
    discriminator at their fresh initialisation. A fixed action std stays this run's
    (`network.log_std`, `network.log_std_lower_body`); a learned one is copied."""
    char, lat, goal = t.env.char_obs_size, t.env.latent_dim, t.env.goal_dim
    src_goal = tensors["obs_norm"]["mean"].numel() - char - lat
    carried = carried_goal_inputs(source_task, src_goal, t.env.task)  # this run's goal index -> source's
    for name, net in (("policy", t.policy), ("value", t.value)):
        if name not in tensors:
            continue
        src = tensors[name]
        dst = net.state_dict()
        for key, value in src.items():
            if key == "log_std" and not t.cfg.network.learn_std:
                continue  # a fixed exploration std is this run's choice, not the source's
            if key.endswith(".0.weight") and value.shape[0] == dst[key].shape[0]:
                # the input layer, whatever the two goals' sizes: only the carried goal inputs
                # keep their weights (equal sizes alone do not make two tasks' goals alike)
                w = torch.zeros_like(dst[key])
                w[:, :char], w[:, char + goal:] = value[:, :char], value[:, char + src_goal:]
                for d, (src_d, _) in carried.items():  # the same weight: the scale is in the statistics
                    w[:, char + d] = value[:, char + src_d]
                dst[key] = w
            elif dst[key].shape == value.shape:
                dst[key] = value.clone()
            else:
                raise ValueError(f"cannot warm-start {name}.{key}: shapes {tuple(value.shape)} vs {tuple(dst[key].shape)}")
        net.load_state_dict(dst)
    src_norm = tensors["obs_norm"]
    fresh = [char + d for d in range(goal) if d not in carried]
    if fresh:
        # goal inputs not carried over: the running count is the source's (millions), so their
        # statistics would barely move from 0 / 1; start them at this run's first observations,
        # the variance no lower than the fresh 1 (features constant at the start, such as the
        # block's rotation and velocities, keep unit variance)
        var, mean = torch.var_mean(t.obs[:, fresh].double(), dim=0, unbiased=False)
        t.obs_norm.mean[fresh] = mean
        t.obs_norm.var[fresh] = var.clamp_min(1.0)
    for key in ("mean", "var"):
        buf = getattr(t.obs_norm, key)
        buf[:char], buf[char + goal:] = src_norm[key][:char], src_norm[key][char + src_goal:]
        for d, (src_d, scale) in carried.items():  # the source's statistics of the goal inputs carried over
            # x_src = scale x: (x - m / scale) / (s / scale) = (x_src - m) / s
            buf[char + d] = src_norm[key][char + src_d] / (scale if key == "mean" else scale ** 2)
    t.obs_norm.count.copy_(src_norm["count"])
    if "discriminator" in tensors:
        try:
            t.disc.load_state_dict(tensors["discriminator"])
        except RuntimeError as err:  # another network.discriminator_hidden
            shapes = {k: tuple(v.shape) for k, v in tensors["discriminator"].items() if k.endswith("weight")}
            raise PadlError(f"cannot warm-start the discriminator: the source's layers are {shapes}; "
                            "set network.discriminator_hidden to match") from err
        t.disc_norm.load_state_dict(tensors["disc_norm"])


def carried_goal_inputs(source_task: str | None, source_goal_dim: int, task) -> dict[int, tuple[int, float]]:
    """Which goal inputs a warm start copies from its source: this run's goal index -> (the
    source's index, scale), the source's feature reading as scale x this run's. A different
    task named: the target's ground position where both goals hold one (`target_xy_dims`,
    scale 1), or a block task's position read as a facing direction d* (`target_dir_dims`): a
    block `task.config.direction_block_m` away along d*. Otherwise, the same goal size: all of
    them (the same task, or one the caller vouches for)."""
    source = TASKS.get(source_task) if source_task else None
    if source is not None and source.name != task.name:
        if source.target_xy_dims is not None and task.target_xy_dims is not None:
            return {d: (s, 1.0) for d, s in zip(task.target_xy_dims, source.target_xy_dims)}
        if source.target_xy_dims is not None and task.target_dir_dims is not None:
            scale = float(task.config.direction_block_m)
            return {d: (s, scale) for d, s in zip(task.target_dir_dims, source.target_xy_dims)}
        return {}
    if source_goal_dim == task.goal_dim:
        return {d: (d, 1.0) for d in range(task.goal_dim)}
    return {}
