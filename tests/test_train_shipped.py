"""scripts/train_shipped.sh's stage logic, with `padl` replaced by a stand-in that records its
arguments: which init a stage gets, resuming, skipping finished stages, and stopping."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "train_shipped.sh"

STAND_IN = """#!/usr/bin/env bash
echo "$*" >> "$PADL_LOG"
if [ "$1" = train ]; then
  while [ $# -gt 0 ]; do [ "$1" = --out ] && mkdir -p "$2" && touch "$2/model.pt"; shift; done
fi
exit "${PADL_RC:-0}"
"""


@pytest.fixture
def padl(tmp_path):
    exe = tmp_path / "padl"
    exe.write_text(STAND_IN)
    exe.chmod(0o755)
    log = tmp_path / "calls.log"

    def run(runs: Path, *stages: str, rc: int = 0) -> tuple[subprocess.CompletedProcess, list[str]]:
        if log.exists():
            log.unlink()
        env = {**os.environ, "PADL": str(exe), "PADL_LOG": str(log), "PADL_RC": str(rc)}
        done = subprocess.run(["bash", str(SCRIPT), str(runs), *stages], cwd=ROOT, env=env,
                              capture_output=True, text=True)
        return done, log.read_text().splitlines() if log.exists() else []

    return run


def test_a_stage_whose_init_is_gone_starts_from_the_committed_policy(padl, tmp_path):
    runs = tmp_path / "runs"
    done, calls = padl(runs, "strike_c1")
    assert done.returncode == 0, done.stderr
    assert f"{runs}/strike is gone; starting from the committed strike policy" in done.stdout
    assert len(calls) == 1
    args = calls[0].split()
    assert args[:3] == ["train", "--out", f"{runs}/strike_c1"]
    assert args[args.index("--init") + 1] == "padl/data/checkpoints/policies/strike"
    assert "ppo.policy_warmup_samples=500000" in args and args[args.index("--recipe") + 1] == "strike"
    assert (runs / "strike_c1" / ".done").exists()
    assert not (runs / "policies").exists()  # named stages alone: no exports


def test_a_stage_from_another_task_falls_back_to_the_policy_its_init_became(padl, tmp_path):
    runs = tmp_path / "runs"
    done, calls = padl(runs, "facing_c1")
    assert done.returncode == 0, done.stderr
    facing = calls[0].split()
    assert facing[facing.index("--init") + 1] == "padl/data/checkpoints/policies/location"
    assert facing[facing.index("--recipe") + 1] == "facing"
    # the stage that made the shipped location policy, its init (stage skill_run) gone: its own task's
    done, calls = padl(runs, "location")
    location = calls[0].split()
    assert location[location.index("--init") + 1] == "padl/data/checkpoints/policies/location"
    # once that stage has run, a later stage from it takes the run, not the committed policy
    (runs / "facing_c1" / ".done").unlink()
    (runs / "facing_c1" / "model.pt").unlink()
    done, calls = padl(runs, "facing_c1")
    facing = calls[0].split()
    assert facing[facing.index("--init") + 1] == f"{runs}/location" and "is gone" not in done.stdout


def test_an_init_run_that_exists_is_used_and_finished_stages_are_skipped(padl, tmp_path):
    runs = tmp_path / "runs"
    (runs / "location").mkdir(parents=True)
    (runs / "location" / "model.pt").touch()
    done, calls = padl(runs, "location_c1")
    assert done.returncode == 0 and "is gone" not in done.stdout
    args = calls[0].split()
    assert args[args.index("--init") + 1] == f"{runs}/location"
    done, calls = padl(runs, "location_c1")
    assert "== location_c1: done" in done.stdout and calls == []


def test_an_interrupted_stage_resumes_and_a_stopped_one_is_not_marked_done(padl, tmp_path):
    runs = tmp_path / "runs"
    (runs / "strike_c1").mkdir(parents=True)
    (runs / "strike_c1" / "model.pt").touch()
    done, calls = padl(runs, "strike_c1", rc=143)  # stopped by SIGTERM again
    assert done.returncode != 0
    assert "== strike_c1: resuming" in done.stdout
    assert calls == [f"train --out {runs}/strike_c1 --resume --samples 8000000"]
    assert not (runs / "strike_c1" / ".done").exists()
    done, _ = padl(runs, "strike_c1")
    assert done.returncode == 0 and (runs / "strike_c1" / ".done").exists()


def test_a_stage_that_reached_its_samples_unmarked_is_marked_done_without_training(padl, tmp_path):
    runs = tmp_path / "runs"
    (runs / "location_c1").mkdir(parents=True)
    (runs / "location_c1" / "model.pt").touch()
    (runs / "location_c1" / "metrics.json").write_text('{\n  "samples": 8003584,\n  "wall_s": 1772.6\n}\n')
    done, calls = padl(runs, "location_c1")
    assert done.returncode == 0 and calls == []
    assert "== location_c1: finished (8003584 samples)" in done.stdout and "is gone" not in done.stdout
    assert (runs / "location_c1" / ".done").exists()


def test_a_stage_from_a_snapshot_takes_it_and_falls_back_to_its_tasks_committed_policy(padl, tmp_path):
    runs = tmp_path / "runs"
    done, calls = padl(runs, "location_c2")  # location_c1's snapshot is not there
    args = calls[0].split()
    assert f"{runs}/location_c1/snapshots/007004160 is gone" in done.stdout
    assert args[args.index("--init") + 1] == "padl/data/checkpoints/policies/location"
    assert "ppo.policy_warmup_samples=500000" in args
    snap = runs / "location_c1" / "snapshots" / "007004160"
    snap.mkdir(parents=True)
    (snap / "model.pt").touch()
    (runs / "location_c2" / ".done").unlink()
    (runs / "location_c2" / "model.pt").unlink()
    done, calls = padl(runs, "location_c2")
    args = calls[0].split()
    assert args[args.index("--init") + 1] == str(snap) and "is gone" not in done.stdout
    assert "policy_warmup" not in calls[0] and "tracking.weight=0.281" in args


def test_a_full_run_exports_each_shipped_policy_from_where_it_came(padl, tmp_path):
    runs = tmp_path / "runs"
    done, calls = padl(runs)
    assert done.returncode == 0, done.stderr
    exports = [c.split() for c in calls if c.startswith("export ")]
    sources = {e[e.index("--out") + 1].rsplit("/", 1)[1]: e[1] for e in exports}
    assert sources == {"skill": f"{runs}/skill", "location": f"{runs}/location",
                       "strike": f"{runs}/strike_c8/snapshots/000253952", "facing": f"{runs}/facing_c7/snapshots/001007616"}
    assert all("--with-critics" in e for e in exports)
    mirrors = {e[e.index("--out") + 1].rsplit("/", 1)[1]: e[e.index("--mirror") + 1] for e in exports}
    assert mirrors == {"skill": "off", "location": "left", "strike": "off", "facing": "off"}
