"""Reference-action warm-up of a skill policy (a sample-efficiency switch, off in the
paper preset: `ppo.bc_epochs`).

Before PPO, the policy's mean is fitted by least squares to the clips' reference
actions: at every frame of every clip (on the control grid), the policy input is
that frame's character observation with the clip's latent z, and the target is the
action whose PD targets are the clip's pose one control step later
(`padl.env.actions.pd_targets_to_actions`). A step of PD control toward the next
reference pose is what the discriminator pays most for (`benchmarks/discriminator_check.py`),
so the policy starts by following its clip (open loop, it falls within about a
second) instead of holding the default pose; PPO then has to add the balance.
"""

from __future__ import annotations

import torch
from torch import Tensor

from padl.env.actions import ActionMapping, pd_targets_to_actions
from padl.motion.library import MotionLibrary
from padl.rl.networks import GaussianPolicy
from padl.rl.normalizer import RunningNormalizer


def reference_actions(library: MotionLibrary, mapping: ActionMapping, latents: Tensor, dt: float
                      ) -> tuple[Tensor, Tensor]:
    """Policy inputs [s, z] (M, 140 + D) at every control-grid frame that has a next one, and
    the actions (M, 31) whose PD targets are the clip's pose dt later (clipped to the joint ranges)."""
    inputs, actions = [], []
    for c in range(library.num_clips):
        times = torch.arange(0.0, float(library.duration[c]) - dt + 1e-9, dt, dtype=torch.float64)
        if len(times) == 0:
            continue
        clips = torch.full((len(times),), c)
        obs = library.observations(library.state(clips, times)).float()
        nxt = library.state(clips, times + dt).qpos[:, 7:].float()
        targets = torch.clamp(nxt, mapping.low, mapping.high)
        inputs.append(torch.cat((obs, latents[c].float().expand(len(times), -1)), dim=-1))
        actions.append(pd_targets_to_actions(targets, mapping))
    return torch.cat(inputs), torch.cat(actions)


def fit_policy_mean(policy: GaussianPolicy, obs_norm: RunningNormalizer, inputs: Tensor, actions: Tensor,
                    epochs: int, lr: float = 1e-3, batch: int = 256, generator: torch.Generator | None = None
                    ) -> dict[str, float]:
    """Update `obs_norm` with `inputs`, then fit the policy mean to `actions` (MSE, Adam).
    Returns the mean squared error before and after."""
    obs_norm.update(inputs)
    x = obs_norm(inputs).detach()
    params = list(policy.mean.parameters())
    optimizer = torch.optim.Adam(params, lr=lr)

    def mse() -> float:
        with torch.no_grad():
            return float((policy.mean(x) - actions).square().mean())

    before = mse()
    for _ in range(epochs):
        for idx in torch.randperm(len(x), generator=generator).split(batch):
            loss = (policy.mean(x[idx]) - actions[idx]).square().mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
    return {"mse_before": round(before, 5), "mse_after": round(mse(), 5), "frames": len(x), "epochs": epochs}
