"""Mixed precision for the networks whose outputs tolerate it (discriminator, value; the policy on request).

CPUs with AMX tiles (Intel Sapphire Rapids and later) run bfloat16 matrix products
~6x faster than float32 (docs/training.md, "bfloat16"); the update's discriminator
passes, gradient penalty included, are where the training step spends most of its
arithmetic. Parameters, optimiser state and every loss stay float32 (autocast casts
the weights per product). The policy is float32 unless `network.bf16_policy` says otherwise:
bfloat16 moves its log-probabilities by up to ~0.3 nat against float32 (31 action dimensions
at a small std), which PPO's importance ratio exp(log pi - log pi_old) would magnify if the
rollout and the update differed; with the switch both run the same bfloat16 products, and
their log-probabilities agree exactly whatever the batch (tests/rl/test_networks.py).
"""

from __future__ import annotations

import contextlib

import torch
from torch import Tensor, nn


def bf16_fast_on_this_cpu() -> bool:
    """True when this CPU has AMX tiles or AVX-512 BF16 (hardware bfloat16 products)."""
    cpu = torch.cpu
    for name in ("_is_amx_tile_supported", "_is_avx512_bf16_supported"):
        check = getattr(cpu, name, None)
        if check is not None and check():
            return True
    return False


def resolve_bf16(setting: bool | None, device: torch.device | str = "cpu") -> bool:
    """`None` (auto): on where this CPU multiplies bfloat16 in hardware, off on a GPU (the switch
    `network.bf16: true` turns it on there); a bool forces it."""
    if setting is not None:
        return bool(setting)
    return torch.device(device).type == "cpu" and bf16_fast_on_this_cpu()


def maybe_autocast(enabled: bool, device_type: str = "cpu"):
    """A bfloat16 autocast region on `device_type` when `enabled`, else a no-op context."""
    if not enabled:
        return contextlib.nullcontext()
    return torch.autocast(device_type, dtype=torch.bfloat16)


def mixed_forward(net: nn.Sequential, x: Tensor, bf16: bool) -> Tensor:
    """`net`'s hidden layers under bfloat16 autocast when `bf16`; its output layer always float32."""
    with maybe_autocast(bf16, x.device.type):
        hidden = net[:-1](x)
    return net[-1](hidden.float())
