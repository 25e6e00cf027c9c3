"""benchmarks/learning_per_sample.py on tiny real runs: both variants trained, the table, reuse,
and refusals."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from padl.errors import PadlError

_SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "learning_per_sample.py"
_spec = importlib.util.spec_from_file_location("learning_per_sample", _SCRIPT)
lps = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lps)

TINY = ["--recipe", "skill", "--samples", "256", "--seeds", "0",
        "--before-set", "num_envs=4", "--before-set", "ppo.horizon=8", "--before-set", "ppo.minibatches=2",
        "--before-set", "discriminator.epochs=0",
        "--after-set", "num_envs=4", "--after-set", "ppo.horizon=8", "--after-set", "ppo.minibatches=2",
        "--after-set", "discriminator.epochs=1"]


def test_both_variants_train_to_the_samples_and_are_reused(tmp_path, capsys):
    args = [*TINY, "--runs", str(tmp_path)]
    lps.main(args)
    table = capsys.readouterr().out
    rows = [line for line in table.splitlines() if line.startswith("| ")]
    assert rows[0] == "| samples | before s0 | after s0 |"
    assert [r.split(" |")[0] for r in rows[1:5]] == ["| 64", "| 128", "| 192", "| 256"]  # the quarters
    assert rows[5].startswith("| wall s (samples/s) |") and rows[6].startswith("| equal wall time, seed 0 |")
    for variant, epochs in (("before", 0), ("after", 1)):
        run = tmp_path / "skill" / variant / "seed0"
        config = yaml.safe_load((run / "config.yaml").read_text())["train"]
        assert config["discriminator"]["epochs"] == epochs and config["snapshot_samples"] == 64
        assert len(list((run / "snapshots").iterdir())) == 4
    model = tmp_path / "skill" / "after" / "seed0" / "model.pt"
    stamp = model.stat().st_mtime_ns
    lps.main([*args, "--json", "--after-rate", "2.0", "--before-rate", "1.0"])
    data = json.loads(capsys.readouterr().out)
    assert model.stat().st_mtime_ns == stamp  # reused, not trained again
    after = data["results"]["after"]["0"]
    assert after["samples"] == 256 and set(after["quarters"]["4"]) == {"skill_reward", "episode_steps"}


def test_a_run_with_other_settings_is_refused(tmp_path):
    lps.main([*TINY, "--runs", str(tmp_path), "--seeds", "0"])
    with pytest.raises(PadlError, match="other settings"):
        lps.main([*TINY, "--runs", str(tmp_path), "--after-set", "ppo.lr=1e-3"])


def test_bad_input_is_one_error_line(tmp_path):
    proc = subprocess.run([sys.executable, str(_SCRIPT), "--recipe", "nonsense", "--runs", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("padl: error: unknown recipe")
