import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from padl.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _run(*args, cwd=None):
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "osmesa"))
    return subprocess.run([sys.executable, "-m", "padl", *args], capture_output=True, text=True, cwd=cwd, env=env)


def test_character_info_json(capsys):
    assert main(["character", "info", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["nq"] == 38 and out["nv"] == 37 and out["nu"] == 31
    assert out["bodies"][0] == "pelvis" and out["bodies"][-1] == "left_foot" and len(out["bodies"]) == 17
    assert len(out["joints"]) == 31 and out["joints"][9] == "right_elbow"
    assert Path(out["mjcf"]).is_absolute() and Path(out["mjcf"]).is_file()
    assert set(out) == {"nq", "nv", "nu", "bodies", "joints", "mjcf"}


def test_python_dash_m_is_the_same_cli():
    res = _run("character", "info", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["nq"] == 38


@pytest.mark.parametrize(
    "args, message",
    [
        (["bench", "sim", "--num-envs", "0"], "--num-envs"),
        (["render", "--seconds", "-1"], "--seconds"),
        (["render", "--out", "x.avi"], ".mp4"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_user_errors_are_one_line(args, message, tmp_path):
    res = _run(*args, cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("padl: error: ") and message in lines[0]
    assert "Traceback" not in res.stderr and res.stdout == ""
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_bench_sim_json(capsys):
    assert main(["bench", "sim", "--num-envs", "4", "--seconds", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"num_envs", "threads", "substeps", "physics_samples_per_s", "env_samples_per_s", "ratio"}
    assert out["num_envs"] == 4 and out["substeps"] == 4
    assert out["physics_samples_per_s"] > 0 and out["env_samples_per_s"] > 0
    assert out["ratio"] == pytest.approx(out["env_samples_per_s"] / out["physics_samples_per_s"], rel=1e-3)


@pytest.mark.parametrize("name", ["standing.mp4", "standing.gif"])
def test_render_writes_a_video(tmp_path, name, capsys):
    out = tmp_path / "videos" / name
    assert main(["render", "--out", str(out), "--seconds", "0.5", "--width", "96", "--height", "64", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 15 and summary["fps"] == 30.0
    assert out.is_file() and out.stat().st_size > 1000
    assert [p.name for p in out.parent.iterdir()] == [name]  # no temporary file left behind

    import imageio.v2 as imageio

    frames = [f for f in imageio.get_reader(out)]
    assert len(frames) == 15
    frame = np.asarray(frames[5])
    assert frame.shape[:2] == (64, 96)
    assert frame.std() > 5  # a real picture, not a blank frame
