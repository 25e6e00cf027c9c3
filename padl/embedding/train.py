"""Training of the skill embedding (PADL stage 1), resumable, with checkpoints."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import torch
import torch.nn.functional as F
from tqdm import tqdm

from padl.checkpoint import read_checkpoint, write_checkpoint
from padl.config import config_from_dict, config_to_dict
from padl.embedding.features import clip_features, sample_windows
from padl.embedding.model import EmbeddingConfig, SkillEmbeddingModel, is_legacy_embedding_config, masked_mse
from padl.embedding.space import SkillSpace, evaluate
from padl.embedding.text_encoders import TextEncoder, make_text_encoder
from padl.embedding.text_table import write_text_table
from padl.errors import PadlError
from padl.motion.dataset import default_dataset_dir, load_dataset
from padl.motion.library import MotionLibrary


class EmbeddingTrainer:
    def __init__(self, dataset_dir: Path | None, cfg: EmbeddingConfig, text_encoder: TextEncoder | None = None):
        self.cfg = cfg
        self.dataset = load_dataset(dataset_dir, check_clips=True)
        self.library = MotionLibrary(self.dataset)
        self.features = clip_features(self.library, cfg.rate)
        self.text_encoder = text_encoder or make_text_encoder(cfg.text_encoder)
        self.captions = {e.id: e.captions for e in self.dataset.clips}
        caption_clip = torch.tensor([k for k, e in enumerate(self.dataset.clips) for _ in e.captions])
        self.clip_captions = [torch.nonzero(caption_clip == k)[:, 0] for k in range(len(self.dataset.clips))]
        self.caption_embeddings = self.text_encoder.encode(self.dataset.captions())
        allf = torch.cat(self.features)
        torch.manual_seed(cfg.seed)
        self.model = SkillEmbeddingModel(allf.shape[1], self.caption_embeddings.shape[1], cfg)
        self.model.feature_mean.copy_(allf.mean(0))
        self.model.feature_std.copy_(allf.std(0).clamp(min=1e-2))
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=cfg.lr)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.step = 0
        self.history: list[dict] = []
        self.wall_s = 0.0

    def train_step(self) -> dict:
        cfg, g, m = self.cfg, self.generator, self.model
        clips = self.library.sample_clips(cfg.batch_size, g)
        x, valid = sample_windows(self.features, clips, cfg.window, g)
        # every clip's sub-sequences, whatever its dataset weight
        sub_clips = torch.arange(self.library.num_clips).repeat(cfg.subseq_per_clip)
        lengths = torch.randint(cfg.min_subseq, cfg.window + 1, (len(sub_clips),), generator=g)
        xs, vs = sample_windows(self.features, sub_clips, cfg.window, g, lengths)
        x_all, v_all = m.normalize(torch.cat((x, xs))), torch.cat((valid, vs))
        z_all = m.encoder(x_all, v_all)
        recon = masked_mse(m.decoder(z_all), x_all, v_all, cfg.recon_reduction)
        # one caption of each main-batch clip, chosen at random; sub-sequences are reconstruction only
        choice = torch.stack([
            self.clip_captions[c][torch.randint(0, len(self.clip_captions[c]), (1,), generator=g)][0]
            for c in clips.tolist()
        ])
        z_text = m.text_head(self.caption_embeddings[choice])
        align = (1.0 - F.cosine_similarity(z_all[: cfg.batch_size], z_text, dim=-1)).mean()
        loss = recon + cfg.align_weight * align
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(m.parameters(), 1.0)
        self.optimizer.step()
        self.step += 1
        return {"loss": loss.item(), "recon": recon.item(), "align": align.item()}

    @torch.no_grad()
    def clip_latents(self) -> torch.Tensor:
        space = self._space(torch.zeros(self.library.num_clips, self.cfg.latent_dim))
        return torch.stack([space.encode_clip_features(f) for f in self.features])

    def _config(self) -> dict:
        return {
            "kind": "autoencoder",
            "text_encoder": self.text_encoder.name,
            # the built-in dataset is recorded as null, so checkpoints work from any install
            "dataset": None if self.dataset.root.resolve() == default_dataset_dir() else str(self.dataset.root.resolve()),
            "clip_ids": [e.id for e in self.dataset.clips],
            "feature_dim": int(self.model.feature_mean.numel()),
            "text_dim": int(self.caption_embeddings.shape[1]),
            "embedding": config_to_dict(self.cfg),
        }

    def _space(self, latents: torch.Tensor) -> SkillSpace:
        tensors = {"model": self.model.state_dict(), "clip_latents": latents}
        return SkillSpace(self._config(), tensors, self.text_encoder)

    def evaluate(self) -> dict:
        self.model.eval()
        space = self._space(self.clip_latents())
        result = evaluate(space, self.captions, dict(zip(space.clip_ids, self.features)))
        self.model.train()
        return result

    def save(self, out: Path, final: bool = False) -> dict:
        self.model.eval()
        latents = self.clip_latents()
        metrics = {"step": self.step, "wall_s": round(self.wall_s, 1), "history": self.history}
        if final:
            metrics.update(evaluate(self._space(latents), self.captions, dict(zip(self._config()["clip_ids"], self.features))))
        self.model.train()
        tensors = {
            "model": self.model.state_dict(),
            "clip_latents": latents,
            "optimizer": self.optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "step": torch.tensor(self.step),
        }
        write_checkpoint(out, self._config(), tensors, metrics)
        return metrics

    def restore(self, path: Path) -> None:
        config, tensors, metrics = read_checkpoint(path)
        if config.get("kind") != "autoencoder" or "optimizer" not in tensors:
            raise PadlError(f"{path}: not a resumable embedding run")
        check_resumable(path, config)
        self.model.load_state_dict(tensors["model"])
        self.optimizer.load_state_dict(tensors["optimizer"])
        self.generator.set_state(tensors["generator"])
        self.step = int(tensors["step"])
        self.history = list(metrics.get("history", []))
        self.wall_s = float(metrics.get("wall_s", 0.0))


def check_resumable(path: Path, config: dict) -> None:
    if not isinstance(config.get("embedding"), dict):
        raise PadlError(f"{path}: not a resumable embedding run")
    if is_legacy_embedding_config(config["embedding"]):
        raise PadlError(f"{path}: trained with the older feature-averaged loss; it cannot be continued "
                        "under the paper's loss (train a new run)")


def train_embedding(
    dataset_dir: Path | None, out: Path, steps: int | None = None, seed: int = 0, text_encoder: str = "minilm",
    resume: bool = False, overrides: dict | None = None, encoder: TextEncoder | None = None,
    store_texts: Sequence[str] = (),
) -> dict:
    """Train (or, with `resume`, continue) a skill embedding in `out` up to `steps` total steps;
    at the end, store the text encoder's outputs for the captions and `store_texts` beside it."""
    if resume:
        config, _, _ = read_checkpoint(out)
        check_resumable(out, config)
        cfg = config_from_dict(EmbeddingConfig, config["embedding"], "embedding")
        if dataset_dir is None and config.get("dataset"):
            dataset_dir = Path(config["dataset"])
        if steps is not None:
            cfg.steps = steps
    else:
        if (out / "model.pt").exists():
            raise PadlError(f"{out} already holds a run; use --resume to continue it")
        cfg = config_from_dict(EmbeddingConfig, {**(overrides or {}), "seed": seed, "text_encoder": text_encoder})
        if steps is not None:
            cfg.steps = steps
    if cfg.steps < 1:
        raise PadlError("--steps must be at least 1")
    trainer = EmbeddingTrainer(dataset_dir, cfg, encoder)
    if resume:
        trainer.restore(out)
    bar = tqdm(total=cfg.steps, initial=trainer.step, desc="embed train", unit="step")
    t0 = time.perf_counter()
    base_wall = trainer.wall_s
    while trainer.step < cfg.steps:
        stats = trainer.train_step()
        trainer.wall_s = base_wall + time.perf_counter() - t0
        if trainer.step % 25 == 0 or trainer.step == cfg.steps:
            trainer.history.append({"step": trainer.step, **{k: round(v, 5) for k, v in stats.items()}})
        bar.update(1)
        bar.set_postfix(loss=f"{stats['loss']:.4f}", recon=f"{stats['recon']:.4f}", align=f"{stats['align']:.3f}")
        if trainer.step % cfg.checkpoint_every == 0 and trainer.step < cfg.steps:
            trainer.save(out)
    bar.close()
    metrics = trainer.save(out, final=True)
    write_text_table(out, trainer.text_encoder, trainer.dataset.captions() + list(store_texts))
    return metrics
