"""One update on a collected batch: `epochs` passes of PPO over shuffled minibatches (the value
network in the first `value_epochs` of them), the joint discriminator on the same minibatches in
the first `discriminator.epochs`, then the adaptive task weight. Within the run's first
`ppo.policy_warmup_samples` the policy does not move: only the value network and the
discriminator learn."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from torch import Tensor

from padl.env.tasks.rewards import update_task_weight
from padl.rl.discriminator import DiscriminatorLoss, discriminator_loss
from padl.rl.distributed import average_gradients, mean_over_ranks
from padl.rl.ppo_math import ppo_policy_loss, value_loss

if TYPE_CHECKING:
    from padl.rl.trainer import Trainer


def update(t: Trainer, batch: dict[str, Tensor]) -> dict[str, float]:
    """-> the mean policy, value and discriminator losses over the minibatches."""
    p = t.cfg.ppo
    n = batch["obs"].shape[0]
    adv = (batch["adv"] - batch["adv"].mean()) / (batch["adv"].std() + 1e-8)
    value_epochs, disc_epochs = p.value_epochs or p.epochs, t.cfg.discriminator.epochs or p.epochs
    with_policy = t.samples > p.policy_warmup_samples  # this batch's samples are counted already
    sums = {"policy_loss": 0.0, "value_loss": 0.0, "disc_loss": 0.0}
    counts = dict.fromkeys(sums, 0)
    for epoch in range(p.epochs):
        with_value = epoch < value_epochs
        for idx in torch.randperm(n).chunk(p.minibatches):
            pl = vl = None
            if with_policy or with_value:
                with t.times.timing("update_ppo"):
                    pl, vl = policy_value_step(t, batch, idx, adv, with_value=with_value, with_policy=with_policy)
            if pl is not None:
                sums["policy_loss"] += pl.item()
                counts["policy_loss"] += 1
            if vl is not None:
                sums["value_loss"] += vl.item()
                counts["value_loss"] += 1
            if epoch < disc_epochs:
                with t.times.timing("update_disc"):
                    loss = discriminator_step(t, batch, idx)
                sums["disc_loss"] += loss.total.item()
                counts["disc_loss"] += 1
    t.iteration += 1
    adapt_task_weight(t, batch)
    return {k: v / max(counts[k], 1) for k, v in sums.items()}


def policy_value_step(t: Trainer, batch: dict[str, Tensor], idx: Tensor, adv: Tensor,
                      with_value: bool = True, with_policy: bool = True) -> tuple[Tensor | None, Tensor | None]:
    """One Adam step of the policy (`with_policy`) and value (`with_value`, at least one of the
    two) networks on minibatch `idx`: clipped surrogate + value_coef x value loss, gradients
    clipped to grad_clip. A network left out gets no gradient, and Adam leaves it (and its
    moments) as it is. -> (policy loss or None, value loss or None)."""
    p = t.cfg.ppo
    obs = batch["obs"][idx]
    pl = vl = loss = None
    params = []
    if with_policy:
        logp = t.policy.log_prob(obs, batch["actions"][idx])
        pl = loss = ppo_policy_loss(logp, batch["logp"][idx], adv[idx], p.clip)
        params += t.policy.parameters()
    if with_value:
        vl = value_loss(t.value(obs), batch["ret"][idx])
        loss = p.value_coef * vl if loss is None else loss + p.value_coef * vl
        params += t.value.parameters()
    t.optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if t.ranks.active:
        average_gradients(params, t.ranks.world_size)
    torch.nn.utils.clip_grad_norm_(params, p.grad_clip)
    t.optimizer.step()
    return pl, vl


def discriminator_step(t: Trainer, batch: dict[str, Tensor], idx: Tensor) -> DiscriminatorLoss:
    """One Adam step of the joint discriminator on minibatch `idx`: real = transitions of each
    sample's own clip, policy = the sample's transitions, other = transitions of a different
    clip paired with the sample's z (none in a one-clip dataset). The gradient penalty is taken on
    the first `gp_fraction` of the real transitions (a random subset: the minibatch is shuffled);
    every other group goes through the network in one stacked pass."""
    d, lib, dt = t.cfg.discriminator, t.env.library, t.env.sim.control_dt
    clips, z = batch["clips"][idx].cpu(), batch["z"][idx]  # the motion library lives on the CPU
    real_s, real_s2 = (x.to(t.device) for x in lib.sample_demo_transitions(clips, dt, t.env.generator))
    s, s2, zs = [real_s], [real_s2], [z]
    m = len(idx)
    if lib.num_base_clips > 1:
        others = lib.other_clips(clips, t.env.generator)
        oth_s, oth_s2 = (x.to(t.device) for x in lib.sample_demo_transitions(others, dt, t.env.generator))
        s, s2, zs = s + [oth_s], s2 + [oth_s2], zs + [z]
    s, s2, zs = s + [batch["s"][idx]], s2 + [batch["s2"][idx]], zs + [z]
    s, s2, zs = t.disc_norm(torch.cat(s)), t.disc_norm(torch.cat(s2)), torch.cat(zs)
    k = max(1, round(d.gp_fraction * m))  # real rows under the penalty: their pass keeps its graph for it
    rs, rs2 = s[:k].requires_grad_(True), s2[:k].requires_grad_(True)
    logits = torch.cat((t.disc(rs, rs2, zs[:k]), t.disc(s[k:], s2[k:], zs[k:])))
    other_logits = logits[m:2 * m] if lib.num_base_clips > 1 else z.new_zeros(0)
    loss = discriminator_loss(logits[:m], logits[-m:], other_logits, (rs, rs2), d.w_d, d.w_gp, penalised=k)
    t.disc_optimizer.zero_grad(set_to_none=True)
    loss.total.backward()
    if t.ranks.active:
        average_gradients(list(t.disc.parameters()), t.ranks.world_size)
    t.disc_optimizer.step()
    return loss


def adapt_task_weight(t: Trainer, batch: dict[str, Tensor]) -> None:
    """lambda_task towards the task's reward target (location, strike); facing keeps 1."""
    target = t.env.task.reward_target
    if target is not None:
        mean = batch["task_reward"].mean().item()
        if t.ranks.active:  # every rank adapts to the same mean, so lambda stays one number
            mean = mean_over_ranks(mean, t.device)
        t.task_weight = update_task_weight(t.task_weight, mean, target, t.cfg.reward.task_weight_gain)
