"""Every reader of files other people made, fed random and hostile bytes: each refuses with a
PadlError (one `padl: error: ...` line at the CLI), never another exception, and writes nothing."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from padl.errors import PadlError

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

# hostile YAML and text: anchors that expand exponentially, control characters, paths that leave the folder
YAML_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
HOSTILE = [YAML_BOMB, "\x00\x01\x02", "clips:\n  - {id: a, file: ../../etc/passwd, captions: [x]}\n",
           "clips:\n  - {id: a, file: /etc/passwd, captions: [x]}\n", "- {at: 1e309, task: go}\n",
           "- {at: .nan, task: go to the red block}\n", "clips: !!python/object:os.system [ls]\n", "[" * 5000]
texts = st.one_of(st.sampled_from(HOSTILE), st.text(max_size=300), st.binary(max_size=300).map(
    lambda b: b.decode("latin-1")))


def _accepted_or_refused(read, *args) -> None:
    """Run a reader: it may accept its input or refuse it with a PadlError, nothing else."""
    try:
        read(*args)
    except PadlError:
        pass


def _load_dataset(path):
    from padl.motion.dataset import load_dataset

    load_dataset(path.parent, check_clips=True)


def _load_script(path):
    from padl.control.play import load_script

    load_script(path)


def _load_captions(path):
    from padl.motion.importers import load_captions

    load_captions(path)


@pytest.mark.parametrize("read, name", [(_load_dataset, "dataset.yaml"), (_load_script, "script.yaml"),
                                        (_load_captions, "captions.yaml")])
@FUZZ
@given(text=texts)
def test_yaml_readers(tmp_path_factory, read, name, text):
    """dataset.yaml, play scripts and captions files: accepted or refused, and nothing written."""
    path = tmp_path_factory.mktemp("yaml") / name
    path.write_text(text, errors="surrogateescape")
    before = sorted(path.parent.iterdir())
    _accepted_or_refused(read, path)
    assert sorted(path.parent.iterdir()) == before


clip_arrays = st.fixed_dictionaries({
    "fps": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 10**9)),
    "shape": st.tuples(st.integers(0, 40), st.integers(0, 45)),
    "fill": st.sampled_from([0.0, 1.0, np.nan, np.inf, 1e30]),
    "dtype": st.sampled_from(["float32", "float64", "int64", "complex64", "<U3"]),
})


@FUZZ
@given(clip_arrays)
def test_clip_npz(tmp_path_factory, spec):
    from padl.motion.clip import load_clip

    path = tmp_path_factory.mktemp("clip") / "c.npz"
    with np.errstate(invalid="ignore"):
        if spec["dtype"] == "<U3":
            qpos = np.full(spec["shape"], "abc")
        else:
            qpos = np.full(spec["shape"], spec["fill"]).astype(spec["dtype"])
    np.savez(path, fps=spec["fps"], qpos=qpos)
    _accepted_or_refused(load_clip, path)


@FUZZ
@given(st.binary(max_size=2000))
def test_clip_npz_random_bytes(tmp_path_factory, data):
    from padl.motion.clip import load_clip

    path = tmp_path_factory.mktemp("clipb") / "c.npz"
    path.write_bytes(data)
    with pytest.raises(PadlError):
        load_clip(path)


@FUZZ
@given(st.sampled_from(["config.yaml", "model.pt", "metrics.json"]), st.binary(max_size=500))
def test_checkpoint_files(tmp_path_factory, name, data):
    """A real slim policy checkpoint with one file replaced by random bytes."""
    import shutil

    from padl.rl.policy import load_policy

    src = Path(__file__).resolve().parents[1] / "padl" / "data" / "checkpoints" / "policies" / "facing"
    run = tmp_path_factory.mktemp("ck") / "run"
    shutil.copytree(src, run)
    (run / name).write_bytes(data)
    _accepted_or_refused(load_policy, run)


@FUZZ
@given(st.text(max_size=600))
def test_command_parser_lines(text):
    from padl.control.parser import check_command

    _accepted_or_refused(check_command, text)


@FUZZ
@given(st.sampled_from([["bench", "sim"], ["bench", "train"], ["train", "--out", "RUN"], ["play"], ["eval", "task",
                        "--checkpoint", "X"], ["render"]]),
       st.sampled_from(["--num-envs", "--seconds", "--threads", "--seed", "--samples", "--episodes", "--width"]),
       st.one_of(st.sampled_from(["-1", "0", "1e400", "nan", "inf", "-inf", "99999999999999999999", "", "abc", "1.5",
                                  "\x00", "١٢"]), st.text(max_size=12)))
def test_cli_numbers_parse_or_refuse_in_one_line(command, flag, value):
    """Every numeric flag, given anything: parsed into a bounded value or refused with one line."""
    import contextlib
    import io

    from padl.cli import build_parser
    from padl.errors import print_error

    try:
        args = build_parser().parse_args([*command, flag, value])
    except PadlError as exc:
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            print_error(exc)
        assert err.getvalue().startswith("padl: error: ") and err.getvalue().count("\n") == 1
        return
    for name in ("num_envs", "threads", "seed", "samples", "episodes", "width"):
        v = getattr(args, name, None)
        assert v is None or (isinstance(v, int) and 0 <= v <= 2**63)
    for name in ("seconds",):
        v = getattr(args, name, None)
        assert v is None or 0 < v <= 1e7


deepmimic_texts = st.one_of(
    st.sampled_from(['{"Loop": "wrap", "Frames": []}', '{"Loop": "none", "Frames": [[0.03, 1, 2]]}',
                     '{"Frames": [[NaN, 0, 0, 0, 1, 0, 0, 0]]}', '{"Frames": ' + "[" * 3000 + "]" * 3000 + "}",
                     '{"Loop": "wrap", "Frames": [[1e309' + ", 0" * 43 + "]]}", '[1, 2, 3]', "\x00\xff"]),
    st.text(max_size=400),
    st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=50), max_size=6).map(
        lambda frames: '{"Loop": "wrap", "Frames": %s}' % str(frames).replace("nan", "NaN").replace("inf", "Infinity")),
)


@FUZZ
@given(text=deepmimic_texts)
def test_deepmimic_importer(tmp_path_factory, text):
    """DeepMimic motion files: random text, wrong frame widths, NaN and overflowing numbers, deep nesting."""
    from padl.motion.importers.deepmimic import import_deepmimic

    path = tmp_path_factory.mktemp("dm") / "motion.txt"
    path.write_text(text, errors="surrogateescape")
    _accepted_or_refused(import_deepmimic, path)


ase_arrays = st.one_of(
    st.binary(max_size=600),
    st.fixed_dictionaries({"shape": st.tuples(st.integers(0, 30), st.integers(0, 30)),
                           "fill": st.sampled_from([0.0, np.nan, np.inf, 1e30]),
                           "dtype": st.sampled_from(["float32", "float64", "int8", "<U2"])}),
)


@FUZZ
@given(spec=ase_arrays)
def test_ase_importer(tmp_path_factory, spec):
    """ASE `.npy` motion files: random bytes, plain arrays of any dtype and shape, NaN and huge values."""
    from padl.motion.importers.ase import import_ase

    path = tmp_path_factory.mktemp("ase") / "motion.npy"
    if isinstance(spec, bytes):
        path.write_bytes(spec)
    else:
        with np.errstate(invalid="ignore"):  # NaN and inf cast to integers on purpose
            np.save(path, np.full(spec["shape"], spec["fill"]).astype(spec["dtype"]))
    _accepted_or_refused(import_ase, path)


def test_a_header_declaring_a_billion_frames_is_refused_before_allocation(tmp_path):
    """An .npy header may declare any shape: the reader refuses a huge one without allocating it."""
    import tracemalloc

    from padl.motion.clip import load_clip
    from padl.motion.importers.ase import import_ase

    for name, reader in (("clip.npz", load_clip), ("motion.npy", import_ase)):
        path = tmp_path / name
        header = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000, 38), }"
        raw = b"\x93NUMPY\x01\x00" + len(header.ljust(118) + "\n").to_bytes(2, "little") + (header.ljust(118) + "\n").encode()
        if name.endswith(".npz"):
            import zipfile

            with zipfile.ZipFile(path, "w") as z:
                z.writestr("qpos.npy", raw + b"\x00" * 64)
                z.writestr("fps.npy", raw[:0] + _npy_scalar(30.0))
        else:
            path.write_bytes(raw + b"\x00" * 64)
        tracemalloc.start()
        with pytest.raises(PadlError):
            reader(path)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < 50e6, (name, peak)  # not the 304 GB the header asks for


def _npy_scalar(value: float) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, np.float64(value))
    return buf.getvalue()


def test_symlinks_out_of_a_dataset_are_refused(tmp_path):
    """A clip file inside the dataset folder that is a symlink to a file outside it."""
    from padl.motion.dataset import load_dataset

    outside = tmp_path / "outside.npz"
    outside.write_bytes(b"secret")
    root = tmp_path / "data"
    root.mkdir()
    (root / "walk.npz").symlink_to(outside)
    (root / "dataset.yaml").write_text("clips:\n  - {id: walk, file: walk.npz, captions: [walk]}\n")
    with pytest.raises(PadlError, match="outside the dataset folder"):
        load_dataset(root, check_clips=True)
