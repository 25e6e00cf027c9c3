"""`padl eval skills`: its JSON contract on a tiny skill policy and its refusals."""

import json
import os
import shutil
import subprocess
import sys

import pytest
import yaml

from padl.cli import main
from padl.motion.dataset import default_dataset_dir


def _run(*args, cwd=None):
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "osmesa"))
    return subprocess.run([sys.executable, "-m", "padl", *args], capture_output=True, text=True, cwd=cwd, env=env)


def test_eval_skills_json_contract(policies_dir, tmp_path, capsys):
    plot = tmp_path / "skills.png"
    assert main(["eval", "skills", "--checkpoint", str(policies_dir / "skill"), "--control-steps", "4",
                 "--plot", str(plot), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"per_clip", "confusion", "top1", "fall_rate", "clips", "trajectories", "features", "steps"} <= set(out)
    clips = out["clips"]
    assert len(clips) == 20 and set(out["per_clip"]) == set(clips) == set(out["confusion"])
    assert out["trajectories"] == 61 and out["steps"] == 4 and out["features"] == "pose"
    counts = [n for row in out["confusion"].values() for n in row.values()]
    assert sum(counts) == out["trajectories"]
    assert all(best in clips for row in out["confusion"].values() for best in row)
    diagonal = sum(row.get(clip, 0) for clip, row in out["confusion"].items())
    assert out["top1"] == pytest.approx(diagonal / out["trajectories"], abs=1e-4)
    for clip, row in out["per_clip"].items():
        assert 0 <= row["auc"] <= 1 and row["best"] in clips and 0 <= row["fall_rate"] <= 1
        # the clip its captions cover best gains at least as much over standing as the clip itself does
        assert row["best_gain"] >= row["auc"] - row["standing_auc"] - 1e-4
    assert 0 <= out["fall_rate"] <= 1
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def two_clip_dataset(tmp_path):
    """A dataset with two of the built-in clips: not the clips the shipped skill space holds."""
    src = default_dataset_dir()
    root = tmp_path / "data"
    root.mkdir()
    raw = yaml.safe_load((src / "dataset.yaml").read_text())
    raw["clips"] = [c for c in raw["clips"] if c["id"] in ("walk", "run")]
    for c in raw["clips"]:
        shutil.copy(src / c["file"], root / c["file"])
    (root / "dataset.yaml").write_text(yaml.safe_dump(raw))
    return root


@pytest.mark.parametrize("case", ["unknown checkpoint", "other clips", "not a skill policy", "plot suffix"])
def test_eval_skills_refusals_are_one_line(case, policies_dir, two_clip_dataset, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    skill = str(policies_dir / "skill")
    args, message = {
        "unknown checkpoint": (["--checkpoint", str(tmp_path / "nothing")], "not a checkpoint"),
        "other clips": (["--checkpoint", skill, "--dataset", str(two_clip_dataset)], "differ from the skill space"),
        "not a skill policy": (["--checkpoint", str(policies_dir / "facing")], "skill policy"),
        "plot suffix": (["--checkpoint", skill, "--plot", "x.jpg"], ".png"),
    }[case]
    plot = [] if "--plot" in args else ["--plot", "out.png"]
    res = _run("eval", "skills", *args, *plot, "--control-steps", "2", "--json", cwd=work)
    assert res.returncode == 2, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip() and "Loading weights" not in line]
    assert len(lines) == 1 and lines[0].startswith("padl: error: ") and message in lines[0], res.stderr
    assert list(work.iterdir()) == [] and res.stdout == ""  # no plot, nothing half-written
