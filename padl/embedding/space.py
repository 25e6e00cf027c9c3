"""A trained (or baseline) skill space loaded from a checkpoint: text -> latent, clip latents,
rankings and evaluation. Same interface for `autoencoder`, `raw` and `pca` checkpoints."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor

from padl.checkpoint import read_checkpoint
from padl.embedding.features import clip_windows
from padl.embedding.model import SkillEmbeddingModel, embedding_config_from_saved, masked_mse
from padl.embedding.text_encoders import TextEncoder, make_text_encoder
from padl.embedding.text_table import stored_or_live_encoder
from padl.errors import PadlError

KINDS = ("autoencoder", "raw", "pca")


def default_checkpoint_dir() -> Path:
    return Path(str(resources.files("padl.data") / "checkpoints" / "embedding")).resolve()


class SkillSpace:
    def __init__(self, config: dict, tensors: dict, text_encoder: TextEncoder | None = None):
        self.kind = config.get("kind")
        if self.kind not in KINDS:
            raise PadlError(f"unknown skill-space kind {self.kind!r}")
        self.config = config
        self.clip_ids: list[str] = list(config["clip_ids"])
        self.clip_latents: Tensor = F.normalize(tensors["clip_latents"].float(), dim=-1)
        self.text_encoder = text_encoder or make_text_encoder(config["text_encoder"])
        if self.text_encoder.name != config["text_encoder"]:
            raise PadlError(f"checkpoint was made with text encoder {config['text_encoder']!r}")
        self.model: SkillEmbeddingModel | None = None
        if self.kind == "autoencoder":
            cfg = embedding_config_from_saved(config["embedding"])
            self.model = SkillEmbeddingModel(config["feature_dim"], config["text_dim"], cfg)
            self.model.load_state_dict(tensors["model"])
            self.model.eval()
        elif self.kind == "pca":
            self.pca_mean = tensors["pca_mean"].float()
            self.pca_components = tensors["pca_components"].float()

    @classmethod
    def load(cls, path: str | Path | None = None, text_encoder: TextEncoder | None = None) -> "SkillSpace":
        path = Path(path) if path is not None else default_checkpoint_dir()
        config, tensors, _ = read_checkpoint(path)
        if text_encoder is None and isinstance(config.get("text_encoder"), str):
            text_encoder = stored_or_live_encoder(path, config["text_encoder"])  # its texts.pt, if any
        return cls(config, tensors, text_encoder)

    @property
    def dim(self) -> int:
        return int(self.clip_latents.shape[1])

    @torch.no_grad()
    def encode_text(self, texts: list[str]) -> Tensor:
        """Skill latents of commands. (N,) -> (N, D) unit length."""
        e = self.text_encoder.encode(texts)
        if self.kind == "autoencoder":
            return self.model.text_head(e)
        if self.kind == "pca":
            return F.normalize((e - self.pca_mean) @ self.pca_components, dim=-1)
        return F.normalize(e, dim=-1)

    @torch.no_grad()
    def encode_clip_features(self, features: Tensor) -> Tensor:
        """Motion latent of one clip's features (T, F): the normalised mean over its windows."""
        if self.model is None:
            raise PadlError(f"a {self.kind} skill space has no motion encoder")
        x, valid = clip_windows(self.model.normalize(features), self.model.cfg.window)
        return F.normalize(self.model.encoder(x, valid).mean(0), dim=-1)

    def rank(self, texts: list[str], top: int | None = None) -> list[list[tuple[str, float]]]:
        scores = self.encode_text(texts) @ self.clip_latents.T
        out = []
        for row in scores:
            order = torch.argsort(row, descending=True)[: top or len(self.clip_ids)]
            out.append([(self.clip_ids[i], float(row[i])) for i in order])
        return out


def load_clip_latents(checkpoint: Path | None, clip_ids: list[str]) -> Tensor:
    """(C, D) the motion latents of an embedding checkpoint (default: the shipped one) for a
    dataset whose clips are `clip_ids`, in that order: a checkpoint made on other clips, or on
    the same clips in another order, would pair each clip with another's z."""
    path = Path(checkpoint) if checkpoint is not None else default_checkpoint_dir()
    config, tensors, _ = read_checkpoint(path)
    saved = config.get("clip_ids")
    if "clip_latents" not in tensors or not isinstance(saved, list):
        raise PadlError(f"{path}: not a skill-embedding checkpoint")
    if list(saved) != list(clip_ids):
        if sorted(map(str, saved)) == sorted(clip_ids):
            detail = "the same clips in another order"
        else:
            only_ckpt = sorted(set(map(str, saved)) - set(clip_ids))
            only_data = sorted(set(clip_ids) - set(map(str, saved)))
            detail = "; ".join(part for part in (
                f"only the checkpoint has {', '.join(only_ckpt[:5])}" if only_ckpt else "",
                f"only the dataset has {', '.join(only_data[:5])}" if only_data else "") if part)
        raise PadlError(f"the embedding checkpoint {path} was made on other clips than the dataset's ({detail})")
    return tensors["clip_latents"]


def library_latents(checkpoint: Path | None, library) -> Tensor:
    """(C, D) one motion latent per clip of a `MotionLibrary`: its dataset clips' latents
    (`load_clip_latents`), each variant sharing its clip's."""
    return load_clip_latents(checkpoint, library.base_ids)[library.base_of]


def evaluate(space: SkillSpace, captions: dict[str, list[str]], features: dict[str, Tensor] | None = None) -> dict:
    """Caption retrieval (each caption should rank its own clip first) and reconstruction."""
    texts, truth = [], []
    for clip_id, caps in captions.items():
        for c in caps:
            texts.append(c)
            truth.append(space.clip_ids.index(clip_id))
    scores = space.encode_text(texts) @ space.clip_latents.T
    order = torch.argsort(scores, dim=1, descending=True)
    truth_t = torch.tensor(truth)
    rank = (order == truth_t[:, None]).float().argmax(dim=1)
    recon = None
    if space.model is not None and features:
        errs = []
        with torch.no_grad():
            for f in features.values():
                x, valid = clip_windows(space.model.normalize(f), space.model.cfg.window)
                z = space.model.encoder(x, valid)
                errs.append(float(masked_mse(space.model.decoder(z), x, valid)))
        recon = round(sum(errs) / len(errs), 6)
    return {
        "caption_top1": round(float((rank < 1).float().mean()), 4),
        "caption_top3": round(float((rank < 3).float().mean()), 4),
        "recon_mse": recon,
        "num_clips": len(space.clip_ids),
        "num_captions": len(texts),
    }
