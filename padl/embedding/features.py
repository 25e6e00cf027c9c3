"""Per-frame motion features of dataset clips, and the windows the autoencoder sees."""

from __future__ import annotations

import torch
from torch import Tensor

from padl.motion.library import MotionLibrary


def clip_features(library: MotionLibrary, rate: float) -> list[Tensor]:
    """For each clip, its features (T_c, 140) at `rate` frames per second (float32)."""
    out = []
    for c in range(library.num_clips):
        times = torch.arange(0.0, float(library.duration[c]) + 1e-9, 1.0 / rate, dtype=torch.float64)
        clips = torch.full((len(times),), c, dtype=torch.long)
        out.append(library.observations(library.state(clips, times)))
    return out


def pad_window(frames: Tensor, window: int) -> tuple[Tensor, Tensor]:
    """(L, F) with L <= window -> padded (window, F) and valid mask (window,)."""
    x = frames.new_zeros((window, frames.shape[1]))
    x[: len(frames)] = frames
    valid = torch.zeros(window, dtype=torch.bool)
    valid[: len(frames)] = True
    return x, valid


def clip_windows(features: Tensor, window: int) -> tuple[Tensor, Tensor]:
    """Cut one clip into windows (half-overlapping when longer than `window`).
    (T, F) -> (K, window, F), (K, window)."""
    t = features.shape[0]
    if t <= window:
        starts = [0]
    else:
        stride = max(1, window // 2)
        starts = list(range(0, t - window + 1, stride))
        if starts[-1] != t - window:
            starts.append(t - window)
    pairs = [pad_window(features[s : s + window], window) for s in starts]
    return torch.stack([p[0] for p in pairs]), torch.stack([p[1] for p in pairs])


def sample_windows(
    features: list[Tensor], clips: Tensor, window: int, generator: torch.Generator, lengths: Tensor | None = None
) -> tuple[Tensor, Tensor]:
    """Random windows of the given clips: full windows (or whole short clips), or, with
    `lengths`, random sub-sequences of those lengths (clipped to the clip). -> (B,W,F), (B,W)."""
    xs, valids = [], []
    for k, c in enumerate(clips.tolist()):
        f = features[c]
        length = min(window, len(f)) if lengths is None else min(int(lengths[k]), len(f), window)
        start = int(torch.randint(0, len(f) - length + 1, (1,), generator=generator))
        x, v = pad_window(f[start : start + length], window)
        xs.append(x)
        valids.append(v)
    return torch.stack(xs), torch.stack(valids)
