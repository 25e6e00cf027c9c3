import numpy as np
import pytest

from padl.errors import PadlError
from padl.motion.clip import Clip, load_clip, save_clip
from padl.motion.dataset import ClipEntry, Dataset, default_dataset_dir, load_dataset, save_dataset
from tests.motion.helpers import smooth_motion


def _clip(rng, frames=10):
    return Clip(fps=30.0, qpos=smooth_motion(rng, frames).astype(np.float32), source="test")


def test_clip_round_trip(tmp_path, rng):
    clip = _clip(rng)
    save_clip(tmp_path / "a.npz", clip)
    back = load_clip(tmp_path / "a.npz")
    assert back.fps == 30.0 and back.source == "test"
    assert np.array_equal(back.qpos, clip.qpos)
    assert back.num_frames == 10 and back.duration == pytest.approx(9 / 30)
    assert [p.name for p in tmp_path.iterdir()] == ["a.npz"]


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda q: q.__setitem__((3, 9), np.nan), "NaN"),
        (lambda q: q.__setitem__((2, 12), np.inf), "NaN or inf"),
        (lambda q: q.__setitem__((4, slice(3, 7)), [2.0, 0, 0, 0]), "not unit length"),
    ],
)
def test_clip_validation_rejects_bad_frames(tmp_path, rng, mutate, message):
    clip = _clip(rng)
    mutate(clip.qpos)
    with pytest.raises(PadlError, match=message):
        save_clip(tmp_path / "bad.npz", clip)
    assert not list(tmp_path.iterdir())


def test_clip_validation_shapes_and_fps(tmp_path, rng):
    good = _clip(rng)
    with pytest.raises(PadlError, match="shape"):
        save_clip(tmp_path / "x.npz", Clip(30.0, good.qpos[:, :30]))
    with pytest.raises(PadlError, match="at least 2 frames"):
        save_clip(tmp_path / "x.npz", Clip(30.0, good.qpos[:1]))
    for fps in (0.0, -5.0, float("nan")):
        with pytest.raises(PadlError, match="fps"):
            save_clip(tmp_path / "x.npz", Clip(fps, good.qpos))
    np.savez(tmp_path / "raw.npz", fps=np.float64(30), qpos=good.qpos[:, :10])
    with pytest.raises(PadlError, match="shape"):
        load_clip(tmp_path / "raw.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(PadlError, match="not a readable clip"):
        load_clip(tmp_path / "junk.npz")


def _write_manifest(root, text):
    (root / "dataset.yaml").write_text(text)


def test_dataset_rules(tmp_path, rng):
    save_clip(tmp_path / "a.npz", _clip(rng))
    _write_manifest(tmp_path, "clips:\n- {id: a, file: a.npz, captions: [walk, stroll]}\n")
    ds = load_dataset(tmp_path, check_clips=True)
    assert ds.clips == [ClipEntry("a", "a.npz", ["walk", "stroll"], 1.0, False)]
    cases = {
        "captions: []": "1 to 4 captions",
        "captions: [a, b, c, d, e]": "1 to 4 captions",
        "captions: ['  ']": "non-empty",
        "captions: [walk], weight: 0": "weight",
    }
    for body, message in cases.items():
        _write_manifest(tmp_path, f"clips:\n- {{id: a, file: a.npz, {body}}}\n")
        with pytest.raises(PadlError, match=message):
            load_dataset(tmp_path)
    for file in ("../a.npz", "/etc/passwd", "sub/../../a.npz"):
        _write_manifest(tmp_path, f"clips:\n- {{id: a, file: '{file}', captions: [x]}}\n")
        with pytest.raises(PadlError, match="outside the dataset folder"):
            load_dataset(tmp_path)
    _write_manifest(tmp_path, "clips:\n- {id: a, file: a.npz, captions: [x]}\n- {id: a, file: a.npz, captions: [y]}\n")
    with pytest.raises(PadlError, match="twice"):
        load_dataset(tmp_path)
    _write_manifest(tmp_path, "clips: [oops")
    with pytest.raises(PadlError, match="not valid YAML"):
        load_dataset(tmp_path)
    _write_manifest(tmp_path, "clips:\n- {id: b, file: b.npz, captions: [x]}\n")
    with pytest.raises(PadlError, match="not a readable clip"):
        load_dataset(tmp_path, check_clips=True)


def test_save_dataset_round_trip(tmp_path):
    ds = Dataset(tmp_path, [ClipEntry("a", "a.npz", ["one"], 2.0, True)])
    save_dataset(ds)
    assert load_dataset(tmp_path).clips == ds.clips


def test_builtin_dataset():
    ds = load_dataset(check_clips=True)
    assert ds.root == default_dataset_dir()
    assert len(ds.clips) >= 20
    assert all(2 <= len(c.captions) <= 4 for c in ds.clips)
    assert {"walk", "run", "backflip", "punch", "getup_faceup"} <= {c.id for c in ds.clips}
    assert (ds.root / "ATTRIBUTION.md").is_file() and (ds.root / "LICENSE.DeepMimic.txt").is_file()
