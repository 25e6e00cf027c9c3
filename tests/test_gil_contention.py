"""benchmarks/gil_contention.py: one JSON line per measurement on real rollouts and read-outs; bad input."""

import json
import subprocess
import sys
from pathlib import Path

_SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "gil_contention.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(_SCRIPT), *args], capture_output=True, text=True, timeout=300)


def test_every_work_beside_every_neighbour_at_every_interval_once():
    done = _run("--chunk", "4", "--calls", "3", "--rounds", "2", "--switch-interval", "0.0005", "0.001")
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in done.stdout.splitlines()]
    keys = {(r["switch_interval_s"], r["measured"], r["beside"]) for r in rows}
    assert len(rows) == len(keys) == 2 * 2 * 4
    assert {k[2] for k in keys} == {"nothing", "rollouts", "readouts", "python"}
    assert {k[1] for k in keys} == {"rollout", "readout"} and {k[0] for k in keys} == {0.0005, 0.001}
    for r in rows:
        assert r["chunk"] == 4 and r["rounds"] == 2
        assert 0 < r["min_ms"] <= r["median_ms"] <= r["max_ms"]


def test_bad_input_is_one_error_line_and_no_output():
    done = _run("--rounds", "0")
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith("padl: error: ") and len(done.stderr.strip().splitlines()) == 1
