import json
import math

import numpy as np
import pytest
import torch

from padl.checkpoint import read_checkpoint
from padl.embedding import slerp
from padl.embedding.baselines import build_baseline
from padl.embedding.model import EmbeddingConfig, SkillEmbeddingModel
from padl.embedding.space import SkillSpace
from padl.embedding.text_encoders import make_text_encoder
from padl.embedding.text_table import read_text_table
from padl.embedding.train import EmbeddingTrainer, train_embedding
from padl.errors import PadlError
from padl.motion.clip import Clip, save_clip
from padl.motion.dataset import ClipEntry, Dataset, save_dataset
from tests.motion.helpers import smooth_motion

TINY = {"window": 16, "d_model": 32, "heads": 2, "encoder_layers": 1, "decoder_layers": 1, "ff_dim": 64,
        "text_hidden": 64, "batch_size": 8, "subseq_per_clip": 2, "min_subseq": 4, "lr": 2e-3, "checkpoint_every": 1000}
CAPTIONS = {"stroll": ["walk forward slowly"], "flip": ["do a backflip"], "twirl": ["spin around in place"]}


@pytest.fixture(scope="session")
def minilm():
    return make_text_encoder("minilm")


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny")
    entries = []
    for k, (cid, caps) in enumerate(CAPTIONS.items()):
        q = smooth_motion(np.random.default_rng(k), frames=24)
        save_clip(root / f"{cid}.npz", Clip(30.0, q.astype(np.float32)))
        entries.append(ClipEntry(cid, f"{cid}.npz", caps))
    save_dataset(Dataset(root, entries))
    return root


def _cfg(**extra):
    return EmbeddingConfig(**{**TINY, **extra})


def test_text_encoder_is_frozen_batched_and_cached(minilm):
    e = minilm.encode(["walk forward", "a relaxed walk", "walk forward"])
    assert e.shape == (3, 384) and minilm.dim == 384
    assert torch.equal(e[0], e[2])
    assert torch.allclose(e.norm(dim=-1), torch.ones(3), atol=1e-4)
    assert float(e[0] @ e[1]) > float(e[0] @ minilm.encode(["do a backflip"])[0])
    assert minilm.encode([]).shape == (0, 384)
    with pytest.raises(PadlError, match="unknown text encoder"):
        make_text_encoder("word2vec")


def test_shapes_and_unit_norms():
    cfg = _cfg()
    m = SkillEmbeddingModel(140, 384, cfg)
    x = torch.randn(5, cfg.window, 140)
    valid = torch.ones(5, cfg.window, dtype=torch.bool)
    valid[0, 10:] = False
    z = m.encoder(x, valid)
    assert z.shape == (5, 128) and torch.allclose(z.norm(dim=-1), torch.ones(5), atol=1e-5)
    assert m.decoder(z).shape == (5, cfg.window, 140)
    t = m.text_head(torch.randn(4, 384))
    assert t.shape == (4, 128) and torch.allclose(t.norm(dim=-1), torch.ones(4), atol=1e-5)
    # padded frames do not change the latent
    x2 = x.clone()
    x2[0, 10:] = 100.0
    assert torch.allclose(m.encoder(x2, valid)[0], z[0], atol=1e-5)


def test_loss_falls_and_captions_find_their_clips(tiny_dataset, minilm):
    trainer = EmbeddingTrainer(tiny_dataset, _cfg(), minilm)
    before = trainer.evaluate()
    losses = [trainer.train_step()["loss"] for _ in range(150)]
    assert np.mean(losses[-10:]) < 0.7 * np.mean(losses[:5])
    after = trainer.evaluate()
    assert after["caption_top1"] == 1.0
    assert after["recon_mse"] < before["recon_mse"]
    assert after["num_clips"] == 3 and after["num_captions"] == 3


def test_checkpoint_round_trip_without_text_encoder_weights(tiny_dataset, minilm, tmp_path):
    out = tmp_path / "run"
    metrics = train_embedding(tiny_dataset, out, steps=20, overrides=TINY, encoder=minilm)
    assert metrics["step"] == 20 and set(metrics) >= {"caption_top1", "caption_top3", "recon_mse", "wall_s"}
    config, tensors, _ = read_checkpoint(out)
    assert config["kind"] == "autoencoder" and config["text_encoder"] == "minilm"
    keys = list(tensors["model"])
    assert keys and not any("text_encoder" in k or "word_embeddings" in k or "bert" in k for k in keys)
    assert all(k.startswith(("encoder.", "decoder.", "text_head.", "feature_")) for k in keys)
    assert (out / "model.pt").stat().st_size < 5_000_000  # MiniLM alone is 90 MB
    stored_by, table = read_text_table(out)  # the encoder's outputs for the captions, beside the weights
    assert stored_by == "minilm" and set(table) == {c for caps in CAPTIONS.values() for c in caps}
    torch.load(out / "model.pt", weights_only=True)
    space = SkillSpace.load(out, minilm)
    assert space.clip_latents.shape == (3, 128)
    ranking = space.rank(["do a backflip"], top=2)[0]
    assert len(ranking) == 2 and all(-1.0 <= s <= 1.0 for _, s in ranking)
    with pytest.raises(PadlError, match="already holds a run"):
        train_embedding(tiny_dataset, out, steps=30, overrides=TINY, encoder=minilm)


def test_resume_continues_exactly(tiny_dataset, minilm, tmp_path):
    straight, halves = tmp_path / "straight", tmp_path / "halves"
    train_embedding(tiny_dataset, straight, steps=30, overrides=TINY, encoder=minilm)
    train_embedding(tiny_dataset, halves, steps=15, overrides=TINY, encoder=minilm)
    assert read_checkpoint(halves)[2]["step"] == 15
    metrics = train_embedding(None, halves, steps=30, resume=True, encoder=minilm)
    assert metrics["step"] == 30
    a, b = read_checkpoint(straight)[1]["model"], read_checkpoint(halves)[1]["model"]
    assert all(torch.allclose(a[k], b[k], atol=1e-6) for k in a)


def test_baselines_share_the_query_interface(tiny_dataset, minilm, tmp_path):
    raw = build_baseline("raw", tiny_dataset, tmp_path / "raw", encoder=minilm)
    pca = build_baseline("pca", tiny_dataset, tmp_path / "pca", encoder=minilm, store_texts=["walk forward"])
    assert set(read_text_table(tmp_path / "pca")[1]) == {"walk forward", *(c for caps in CAPTIONS.values() for c in caps)}
    assert raw["caption_top1"] == 1.0 and pca["kind"] == "pca" and pca["recon_mse"] is None
    s_raw, s_pca = SkillSpace.load(tmp_path / "raw", minilm), SkillSpace.load(tmp_path / "pca", minilm)
    assert s_raw.dim == 384 and s_pca.dim == 128
    for space in (s_raw, s_pca):
        z = space.encode_text(["walk forward slowly"])
        assert torch.allclose(z.norm(dim=-1), torch.ones(1), atol=1e-5)
        assert space.rank(["walk forward slowly"])[0][0][0] == "stroll"


def test_slerp():
    a = torch.nn.functional.normalize(torch.randn(128), dim=0)
    b = torch.nn.functional.normalize(torch.randn(128), dim=0)
    assert torch.allclose(slerp(a, b, 0.0), a, atol=1e-6) and torch.allclose(slerp(a, b, 1.0), b, atol=1e-6)
    mid = slerp(a, b, 0.5)
    assert abs(mid.norm().item() - 1) < 1e-6
    assert abs(float(mid @ a) - float(mid @ b)) < 1e-5
    quarter = slerp(a, b, 0.25)
    full = math.acos(float(a @ b))
    assert abs(math.acos(min(1.0, float(quarter @ a))) - 0.25 * full) < 1e-4


def test_query_encode_eval_json(tiny_dataset, minilm, tmp_path, monkeypatch, capsys):
    import io

    from padl.cli import main

    out = tmp_path / "run"
    train_embedding(tiny_dataset, out, steps=10, overrides=TINY, encoder=minilm)
    monkeypatch.setattr("sys.stdin", io.StringIO("do a backflip\n\nspin around\n"))
    assert main(["embed", "query", "--checkpoint", str(out), "--top", "2", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["command"] for r in rows] == ["do a backflip", "spin around"]
    assert all(len(r["ranking"]) == 2 and set(r["ranking"][0]) == {"clip", "score"} for r in rows)
    assert main(["embed", "encode", "walk", "--checkpoint", str(out), "--json"]) == 0
    latent = json.loads(capsys.readouterr().out)["latent"]
    assert len(latent) == 128 and abs(np.linalg.norm(latent) - 1) < 1e-4
    assert main(["embed", "eval", "--checkpoint", str(out), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert set(ev) == {"caption_top1", "caption_top3", "recon_mse", "num_clips", "num_captions"}


def test_shipped_checkpoint(minilm):
    from padl.embedding.space import default_checkpoint_dir

    config, tensors, metrics = read_checkpoint(default_checkpoint_dir())
    assert config["kind"] == "autoencoder" and config["dataset"] is None  # the built-in dataset
    assert not any("word_embeddings" in k or "bert" in k for k in tensors["model"])
    space = SkillSpace.load(text_encoder=minilm)
    assert space.clip_latents.shape == (20, 128)
    top = [r[0][0] for r in space.rank(["walk forward", "do a backflip", "crawl on hands and knees"])]
    assert top == ["walk", "backflip", "crawl"]
    assert metrics["step"] == config["embedding"]["steps"]


def test_local_sentence_transformers_folder_and_missing_clip(tmp_path):
    from padl.embedding.text_encoders import minilm_path

    st = make_text_encoder(f"st:{minilm_path()}")
    assert st.dim == 384 and st.encode(["hello"]).shape == (1, 384)
    with pytest.raises(PadlError, match="not a sentence-transformers model folder"):
        make_text_encoder(f"st:{tmp_path}")
    with pytest.raises(PadlError, match="open_clip|no checkpoint"):
        make_text_encoder(f"clip:{tmp_path / 'missing.pt'}")


def test_the_reconstruction_term_sums_a_frames_features_and_averages_frames():
    from padl.embedding.model import masked_mse

    pred = torch.zeros(2, 3, 4)
    target = torch.zeros(2, 3, 4)
    target[0, 0] = torch.tensor([1.0, 2.0, 0.0, 0.0])  # squared error 5 over the frame's 4 features
    target[1, 2] = torch.tensor([0.0, 0.0, 3.0, 0.0])  # 9, but this frame is padding
    target[1, 0] = torch.tensor([1.0, 1.0, 1.0, 1.0])  # 4
    valid = torch.tensor([[True, True, False], [True, False, False]])
    assert masked_mse(pred, target, valid, "sum").item() == pytest.approx((5 + 0 + 4) / 3)
    assert masked_mse(pred, target, valid).item() == pytest.approx((5 / 4 + 0 + 4 / 4) / 3)


def test_each_batch_reconstructs_sub_sequences_of_every_clip(tiny_dataset, minilm, monkeypatch):
    import padl.embedding.train as train_module

    seen = []
    real = train_module.sample_windows

    def spy(features, clips, window, generator, lengths=None):
        if lengths is not None:
            seen.append(sorted(clips.tolist()))
            assert ((lengths >= 4) & (lengths <= 16)).all()  # min_subseq .. window
        return real(features, clips, window, generator, lengths)

    monkeypatch.setattr(train_module, "sample_windows", spy)
    trainer = EmbeddingTrainer(tiny_dataset, _cfg(subseq_per_clip=2), minilm)
    for _ in range(3):
        trainer.train_step()
    assert seen == [[0, 0, 1, 1, 2, 2]] * 3  # the three clips twice each, in every batch


def test_the_loss_is_the_papers_sum_plus_a_tenth_of_the_alignment(tiny_dataset, minilm):
    trainer = EmbeddingTrainer(tiny_dataset, _cfg(), minilm)
    stats = trainer.train_step()
    assert stats["loss"] == pytest.approx(stats["recon"] + 0.1 * stats["align"], rel=1e-5)
    # summed over the 140 features: far above the per-feature mean a unit-variance error gives
    assert stats["recon"] > 10


def test_an_embedding_training_step_leaves_the_text_encoder_unchanged(tiny_dataset, minilm):
    trainer = EmbeddingTrainer(tiny_dataset, _cfg(), minilm)
    frozen = {k: v.clone() for k, v in minilm._model.state_dict().items()}
    head = {k: v.clone() for k, v in trainer.model.text_head.state_dict().items()}
    captions = minilm.encode(["do a backflip"]).clone()
    for _ in range(2):
        trainer.train_step()
    after = minilm._model.state_dict()
    assert frozen.keys() == after.keys() and all(torch.equal(frozen[k], after[k]) for k in frozen)
    assert not any(p.requires_grad for p in minilm._model.parameters())
    assert not all(torch.equal(head[k], v) for k, v in trainer.model.text_head.state_dict().items())  # the head trains
    minilm._cache.clear()
    assert torch.allclose(minilm.encode(["do a backflip"]), captions, atol=1e-6)


def test_checkpoints_made_with_the_feature_averaged_loss_load_but_do_not_resume(tiny_dataset, minilm, tmp_path):
    import yaml

    out = tmp_path / "old"
    train_embedding(tiny_dataset, out, steps=5, overrides=TINY, encoder=minilm)
    config = yaml.safe_load((out / "config.yaml").read_text())
    emb = config["embedding"]
    del emb["recon_reduction"], emb["subseq_per_clip"]
    emb["subseq_batch"] = 8  # as written before the paper's loss
    (out / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    assert SkillSpace.load(out, minilm).model.cfg.recon_reduction == "mean"
    with pytest.raises(PadlError, match="cannot be continued"):
        train_embedding(None, out, steps=10, resume=True, encoder=minilm)


def test_clip_latents_are_refused_for_a_dataset_with_other_clips_or_another_order(tmp_path):
    from padl.embedding.space import default_checkpoint_dir, load_clip_latents

    ids = read_checkpoint(default_checkpoint_dir())[0]["clip_ids"]
    assert load_clip_latents(None, ids).shape == (20, 128)
    swapped = [ids[1], ids[0], *ids[2:]]
    with pytest.raises(PadlError, match="other clips.*another order"):
        load_clip_latents(None, swapped)
    with pytest.raises(PadlError, match="only the checkpoint has backflip; only the dataset has moonwalk"):
        load_clip_latents(None, ["moonwalk", *ids[1:]])
