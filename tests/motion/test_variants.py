"""Clip variants: derived at load, sharing their clip's latent and captions, with a bounded slip."""

import math

import numpy as np
import pytest
import torch
import yaml

from padl.character.mirror import mirror_qpos
from padl.character.rotations import heading_angle
from padl.embedding.space import library_latents
from padl.errors import PadlError
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.motion.variants import VariantConfig, make_variant, parse_variant, stance_foot_speed, turn_qpos

DATASET = load_dataset()


def test_the_library_adds_each_declared_variant_after_the_clips_with_its_clips_latent_and_weight():
    plain = MotionLibrary(DATASET)
    lib = MotionLibrary(DATASET, VariantConfig(mirror=1.0, turn=0.5))
    declared = [f"{e.id}@{v}" for e in DATASET.clips for v in e.variants]
    assert lib.clip_ids == plain.clip_ids + declared and len(declared) == 40
    assert lib.num_base_clips == plain.num_clips == 20
    walk_mirror = lib.index("walk@mirror")
    assert lib.base_ids[lib.base_of[walk_mirror]] == "walk"
    latents = library_latents(None, lib)
    assert torch.equal(latents[walk_mirror], latents[lib.index("walk")])
    assert torch.equal(latents[:20], library_latents(None, plain))
    assert lib.weights[lib.index("walk@turn:+15")] == 0.5 * lib.weights[lib.index("walk")]
    assert torch.equal(lib.qpos[lib.start[walk_mirror]:lib.start[walk_mirror] + lib.num_frames[walk_mirror]],
                       torch.as_tensor(mirror_qpos(DATASET.load_clip("walk").qpos), dtype=torch.float64))
    lib.reweight({"*": 0.1, "walk": 2.0})  # variants follow their clips
    assert lib.weights[lib.index("walk@turn:-30")] == pytest.approx(1.0)
    assert lib.weights[lib.index("kick@mirror")] == pytest.approx(0.1)
    only_mirror = MotionLibrary(DATASET, VariantConfig(mirror=1.0))  # a kind at weight 0 is left out
    assert only_mirror.num_clips == 40 and not any("turn" in c for c in only_mirror.clip_ids)


def test_other_clips_never_pair_a_clip_with_its_own_variants():
    lib = MotionLibrary(DATASET, VariantConfig(mirror=1.0, turn=1.0))
    clips = torch.arange(lib.num_clips).repeat(50)
    others = lib.other_clips(clips, torch.Generator().manual_seed(0))
    assert (others < lib.num_base_clips).all() and (lib.base_of[others] != lib.base_of[clips]).all()
    assert set(others.tolist()) == set(range(lib.num_base_clips))


def test_a_turn_turns_the_heading_at_its_rate_and_keeps_steps_and_joints():
    clip = DATASET.load_clip("walk")
    q = clip.qpos.astype(np.float64)
    turned = turn_qpos(q, clip.fps, 30.0)
    t = np.arange(len(q)) / clip.fps
    extra = heading_angle(torch.as_tensor(turned[:, 3:7])) - heading_angle(torch.as_tensor(q[:, 3:7]))
    extra = torch.remainder(extra + math.pi, 2 * math.pi) - math.pi
    assert np.allclose(extra.numpy(), np.deg2rad(30.0) * t, atol=1e-9)
    assert np.array_equal(turned[:, 7:], q[:, 7:]) and np.array_equal(turned[:, 2], q[:, 2])
    steps = lambda x: np.linalg.norm(np.diff(x[:, :2], axis=0), axis=1)  # noqa: E731
    assert np.allclose(steps(turned), steps(q), atol=1e-12)
    # walking forward and turning left, the path bends to the left of the straight one
    assert turned[-1, 1] - q[-1, 1] > 0.05
    assert np.array_equal(make_variant(clip, "mirror").qpos, mirror_qpos(clip.qpos))


def test_every_declared_turn_adds_little_stance_foot_slip():
    """Built-in turn rates: the planted foot slides at most 0.1 m/s faster than in the clip."""
    for entry in DATASET.clips:
        clip = DATASET.load_clip(entry.id)
        base = stance_foot_speed(clip.qpos, clip.fps)
        for name in entry.variants:
            if name.startswith("turn"):
                added = stance_foot_speed(make_variant(clip, name).qpos, clip.fps) - base
                assert added < 0.1, (entry.id, name, added)


@pytest.mark.parametrize("rates, words", [("[0]", "unknown variant"), ("[120]", "unknown variant"),
                                          ("[x]", "not a number"), ("[10, 10]", "repeats"), ("5", "list")])
def test_bad_turn_rates_are_refused(tmp_path, rates, words):
    from padl.motion.clip import Clip, save_clip

    save_clip(tmp_path / "a.npz", Clip(30.0, DATASET.load_clip("walk").qpos))
    (tmp_path / "dataset.yaml").write_text(f"clips:\n- {{id: a, file: a.npz, captions: [walk], turn_rates_deg_s: {rates}}}\n")
    with pytest.raises(PadlError, match=words):
        load_dataset(tmp_path)


def test_variant_names_parse_or_are_refused():
    assert parse_variant("mirror") == ("mirror", 0.0) and parse_variant("turn:-15") == ("turn", -15.0)
    for bad in ("turn:", "turn:abc", "spin:+5", "turn:nan"):
        with pytest.raises(PadlError):
            parse_variant(bad)
    with pytest.raises(PadlError, match="variants.turn"):
        VariantConfig(turn=-1.0)


def test_a_run_with_variants_plays_them_under_their_clips_latent(tmp_path):
    from padl.rl.config import PPOConfig, TrainConfig, make_run_env
    from padl.rl.trainer import train

    cfg = TrainConfig(num_envs=8, samples=128, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      variants=VariantConfig(mirror=1.0, turn=1.0), clip_weights={"*": 0.01, "walk": 1.0})
    library = MotionLibrary(load_dataset(), cfg.variants)
    sim, env = make_run_env(cfg, library, library_latents(None, library))
    played = []
    real_reset = env._reset_envs

    def reset(ids):
        real_reset(ids)
        played.extend(env.clips[ids].tolist())

    env._reset_envs = reset
    with sim:
        train(env, cfg, tmp_path / "run", progress=False)
    assert any(c >= library.num_base_clips for c in played)  # variants were drawn
    assert torch.equal(env.clip_latents[library.index("walk@turn:+30")], env.clip_latents[library.index("walk")])
    saved = yaml.safe_load((tmp_path / "run" / "config.yaml").read_text())["train"]
    assert saved["variants"] == {"mirror": 1.0, "turn": 1.0}
