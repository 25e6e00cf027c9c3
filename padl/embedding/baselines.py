"""Baselines for the paper's comparison: the raw text-encoder embedding (D-dim) or its PCA
to 128-D fitted on the dataset's captions. A clip's latent is the normalised mean of its
captions' latents. Checkpoints have the same layout and query interface as trained ones."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
import torch.nn.functional as F

from padl.checkpoint import write_checkpoint
from padl.embedding.space import SkillSpace, evaluate
from padl.embedding.text_encoders import TextEncoder, make_text_encoder
from padl.embedding.text_table import write_text_table
from padl.errors import PadlError
from padl.motion.dataset import default_dataset_dir, load_dataset

PCA_DIM = 128


def fit_pca(x: torch.Tensor, dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean (D,) and components (D, dim) of x (N, D); with fewer than `dim` independent
    directions the missing components are zero."""
    mean = x.mean(0)
    _, _, v = torch.linalg.svd(x - mean, full_matrices=False)
    comps = torch.zeros(x.shape[1], dim)
    k = min(dim, v.shape[0])
    comps[:, :k] = v[:k].T
    return mean, comps


def build_baseline(kind: str, dataset_dir: Path | None, out: Path, text_encoder: str = "minilm",
                   encoder: TextEncoder | None = None, store_texts: Sequence[str] = ()) -> dict:
    """A raw or PCA baseline checkpoint in `out`, with the text encoder's outputs for the
    captions and `store_texts` stored beside it."""
    if kind not in ("raw", "pca"):
        raise PadlError(f"unknown baseline {kind!r} (raw or pca)")
    dataset = load_dataset(dataset_dir)
    encoder = encoder or make_text_encoder(text_encoder)
    captions = {e.id: e.captions for e in dataset.clips}
    emb = {cid: encoder.encode(caps) for cid, caps in captions.items()}
    tensors: dict = {}
    if kind == "pca":
        mean, comps = fit_pca(torch.cat(list(emb.values())), PCA_DIM)
        tensors.update(pca_mean=mean, pca_components=comps)
        project = lambda e: F.normalize((e - mean) @ comps, dim=-1)  # noqa: E731
    else:
        project = lambda e: F.normalize(e, dim=-1)  # noqa: E731
    tensors["clip_latents"] = torch.stack([F.normalize(project(e).mean(0), dim=-1) for e in emb.values()])
    root = None if dataset.root.resolve() == default_dataset_dir() else str(dataset.root.resolve())
    config = {"kind": kind, "text_encoder": encoder.name, "dataset": root, "clip_ids": list(captions)}
    metrics = evaluate(SkillSpace(config, tensors, encoder), captions)
    write_checkpoint(out, config, tensors, metrics)
    write_text_table(out, encoder, dataset.captions() + list(store_texts))
    return {"out": str(out.resolve()), "kind": kind, **metrics}
