import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from padl.cli import main
from padl.motion.dataset import default_dataset_dir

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


def test_bench_sim_json(capsys, bench_backend):
    assert main(["bench", "sim", "--num-envs", "4", "--seconds", "0.3", "--backend", bench_backend, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"backend", "num_envs", "threads", "substeps", "physics_samples_per_s", "env_samples_per_s",
                        "rollout_samples_per_s", "ratio", "env_over_rollout"}
    assert out["backend"] == bench_backend and out["num_envs"] == 4 and out["substeps"] == 4
    assert out["physics_samples_per_s"] > 0 and out["env_samples_per_s"] > 0
    # the rates are rounded to 0.1 sample/s: a slow backend's ratio of them is that much less exact
    rounding = 1e-3 + 0.06 / out["env_samples_per_s"] + 0.06 / out["physics_samples_per_s"]
    assert out["ratio"] == pytest.approx(out["env_samples_per_s"] / out["physics_samples_per_s"], rel=rounding)
    if bench_backend == "mujoco_cpu":  # the stock mujoco.rollout reference exists for the C engine only
        assert out["rollout_samples_per_s"] > 0
        assert out["env_over_rollout"] == pytest.approx(out["env_samples_per_s"] / out["rollout_samples_per_s"],
                                                        rel=1e-3)
    else:
        assert out["rollout_samples_per_s"] is None and out["env_over_rollout"] is None


def test_the_rollout_reference_steps_the_simulators_physics():
    """The benchmark's reference (stock mujoco.rollout) reaches the states the simulator reaches."""
    import torch

    from padl.bench import _RolloutReference
    from padl.sim import SimConfig, make_simulator

    with make_simulator(SimConfig(num_envs=3, threads=2)) as sim:
        ref = _RolloutReference(sim)
        targets = 0.3 * torch.randn(3, sim.layout.num_dofs, generator=torch.Generator().manual_seed(0))
        start = sim.save_physics_state()
        ref.step(start, targets)
        sim.step(targets)
        assert ref.out_state[:, -1].shape == sim.save_physics_state().shape
        assert abs(ref.out_state[:, -1] - sim.save_physics_state()).max() < 1e-9
        ref.close()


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


def test_data_info_builtin(capsys):
    assert main(["data", "info", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"path", "clips", "total_duration_s", "variant_count"}
    assert len(out["clips"]) >= 20
    walk = next(c for c in out["clips"] if c["id"] == "walk")
    assert set(walk) == {"id", "frames", "fps", "duration_s", "captions", "variants"}
    assert walk["variants"][0] == "mirror" and "turn:+15" in walk["variants"] and "turn:-15" in walk["variants"]
    assert next(c for c in out["clips"] if c["id"] == "backflip")["variants"] == ["mirror"]
    assert out["variant_count"] == sum(len(c["variants"]) for c in out["clips"])
    assert walk["duration_s"] == pytest.approx((walk["frames"] - 1) / walk["fps"], abs=1e-3)
    assert out["total_duration_s"] == pytest.approx(sum(c["duration_s"] for c in out["clips"]), abs=1e-2)


def test_data_info_fails_cleanly_on_a_bad_clip(tmp_path):
    (tmp_path / "dataset.yaml").write_text("clips:\n- {id: a, file: a.npz, captions: [walk]}\n")
    (tmp_path / "a.npz").write_bytes(b"garbage")
    res = _run("data", "info", str(tmp_path), "--json")
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.startswith("padl: error: ") and len(res.stderr.strip().splitlines()) == 1


def test_data_import_cli(tmp_path, rng):
    from tests.motion.helpers import smooth_motion, write_ase, write_deepmimic

    write_deepmimic(tmp_path / "humanoid3d_hop.txt", smooth_motion(rng, 12))
    write_ase(tmp_path / "RL_Avatar_Swing_Motion.npy", smooth_motion(rng, 12))
    out = tmp_path / "ds"
    res = _run("data", "import", str(tmp_path / "humanoid3d_hop.txt"), "--format", "deepmimic", "--out", str(out), "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["clips"] == 1
    res = _run("data", "import", str(tmp_path / "RL_Avatar_Swing_Motion.npy"), "--format", "ase", "--out", str(out))
    assert res.returncode == 0, res.stderr
    info = json.loads(_run("data", "info", str(out), "--json").stdout)
    assert [c["id"] for c in info["clips"]] == ["hop", "Swing"]
    res = _run("data", "import", str(tmp_path / "nope.txt"), "--format", "deepmimic", "--out", str(tmp_path / "x"))
    assert res.returncode == 2 and "no such file" in res.stderr and not (tmp_path / "x").exists()


def test_render_motion_video_and_filmstrip(tmp_path, capsys):
    video, strip = tmp_path / "walk.mp4", tmp_path / "walk.png"
    args = ["render-motion", "walk", "--out", str(video), "--filmstrip", str(strip), "--width", "96", "--height", "64"]
    assert main(args + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 39 and video.stat().st_size > 1000
    import imageio.v2 as imageio

    picture = imageio.imread(strip)
    assert picture.shape[:2] == (64, 6 * 48) and picture.std() > 5
    assert main(["render-motion", "no_such_clip", "--out", str(tmp_path / "x.mp4")]) == 2
    assert "no clip 'no_such_clip'" in capsys.readouterr().err


def test_render_motion_shows_a_variant_the_clip_declares(tmp_path, capsys):
    strip = tmp_path / "m.png"
    args = ["render-motion", "walk", "--filmstrip", str(strip), "--width", "96", "--height", "64", "--json"]
    assert main(args + ["--variant", "turn:+15"]) == 0
    assert json.loads(capsys.readouterr().out)["variant"] == "turn:+15" and strip.stat().st_size > 500
    assert main(["render-motion", "walk", "--filmstrip", str(tmp_path / "x.png"), "--variant", "turn:+16"]) == 2
    err = capsys.readouterr().err
    assert "declares no variant 'turn:+16'" in err and err.count("\n") == 1 and not (tmp_path / "x.png").exists()


def test_train_refuses_bad_runs(tmp_path):
    res = _run("train", "--task", "strike", "--out", str(tmp_path / "run"), "--init", str(tmp_path / "other"))
    assert res.returncode == 2 and "not a checkpoint" in res.stderr
    assert not (tmp_path / "run").exists()
    res = _run("train", "--task", "skill", "--out", str(tmp_path / "run"), "--resume")
    assert res.returncode == 2 and "not a checkpoint" in res.stderr
    res = _run("train", "--task", "skill", "--out", str(tmp_path / "run"), "--resume", "--set", "ppo.lr=1e-4")
    assert res.returncode == 2 and "not a checkpoint" in res.stderr
    res = _run("train", "--task", "skill", "--out", str(tmp_path / "run"), "--set", "snapshot_samples=-5")
    assert res.returncode == 2 and "snapshot_samples must be >= 0" in res.stderr and not (tmp_path / "run").exists()
    assert res.stderr.startswith("padl: error: ") and len(res.stderr.strip().splitlines()) == 1
    res = _run("train", "--recipe", "strike", "--out", str(tmp_path / "run"), "--num-envs", "2", "--set",
               "clip_weights={kick: 1.0, moonwalk: 2.0}")
    assert res.returncode == 2 and "clip_weights names clips the dataset does not have: moonwalk" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "run").exists()
    res = _run("train", "--out", str(tmp_path / "run"), "--num-envs", "2", "--set", "network.preset=huge")
    assert res.returncode == 2 and "network.preset must be one of cpu, paper" in res.stderr
    # a dataset of as many clips as the embedding's, in another order: each clip would get another's z
    import shutil

    import yaml

    data = tmp_path / "reordered"
    shutil.copytree(default_dataset_dir(), data)
    spec = yaml.safe_load((data / "dataset.yaml").read_text())
    spec["clips"] = spec["clips"][::-1]
    (data / "dataset.yaml").write_text(yaml.safe_dump(spec))
    res = _run("train", "--task", "skill", "--out", str(tmp_path / "run"), "--dataset", str(data), "--num-envs", "2")
    assert res.returncode == 2 and "other clips than the dataset's (the same clips in another order)" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "run").exists()


def test_benchmark_scripts_refuse_bad_input_as_the_cli_does(tmp_path):
    """One `padl: error:` line on stderr and exit status 2, nothing on stdout."""
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "learning_curves.py"
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "missing")], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("padl: error: ") and "missing" in lines[0]


def test_bench_train_json(capsys, bench_backend):
    """A short training run end to end on each physics backend."""
    assert main(["bench", "train", "--num-envs", "4", "--samples", "256", "--device", "cpu", "--threads", "1",
                 "--backend", bench_backend, "--sim-seconds", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"backend", "num_envs", "samples", "device", "preset", "threads", "wall_s", "train_samples_per_s",
                        "recipe", "task", "start", "physics_us", "rollout_other_us", "update_ppo_us", "update_disc_us",
                        "env_samples_per_s", "train_over_env"}
    assert out["samples"] == 256 and out["device"] == "cpu" and out["backend"] == bench_backend
    assert out["threads"] == (1 if bench_backend == "mujoco_cpu" else None)
    assert out["train_samples_per_s"] > 0 and out["task"] == "skill" and out["recipe"] is None
    assert out["env_samples_per_s"] is None and out["train_over_env"] is None  # --sim-seconds 0: not measured


def test_bench_train_with_a_recipe_names_where_the_time_goes(capsys):
    """The recipe's task and start; the phases' microseconds add up to about the sample's cost."""
    assert main(["bench", "train", "--recipe", "location", "--num-envs", "4", "--samples", "256", "--threads", "1",
                 "--set", "ppo.horizon=8", "--sim-seconds", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["task"] == "location" and out["num_envs"] == 4 and out["samples"] == 256
    assert out["start"].endswith("policies/skill")  # the location recipe's documented start
    phases = sum(out[k] for k in ("physics_us", "rollout_other_us", "update_ppo_us", "update_disc_us"))
    assert 0.5 * 1e6 / out["train_samples_per_s"] <= phases <= 1.01 * 1e6 / out["train_samples_per_s"]
    assert out["env_samples_per_s"] > 0
    assert out["train_over_env"] == pytest.approx(out["train_samples_per_s"] / out["env_samples_per_s"], abs=1e-4)


def test_the_warm_up_step_leaves_every_state_as_it_was(bench_backend):
    from padl.bench import warm_up_step
    from padl.sim import SimConfig, make_simulator

    with make_simulator(SimConfig(backend=bench_backend, num_envs=4)) as sim:
        qpos = sim.get_state().character_qpos().clone()
        qpos[:, 7:] += 0.3  # targets away from the state: the step moves the joints
        sim.reset(torch.arange(4), qpos, torch.zeros(4, 37, dtype=torch.float64))
        before = sim.get_state()
        sim.step(before.dof_pos.float() - 0.5)
        moved = sim.get_state()
        sim.reset(torch.arange(4), qpos, torch.zeros(4, 37, dtype=torch.float64))
        warm_up_step(sim)
        after = sim.get_state()
    assert not torch.allclose(moved.dof_pos, before.dof_pos, atol=1e-3)  # a step does move them
    for name in ("root_pos", "root_quat", "dof_pos", "dof_vel", "body_pos", "body_contact"):
        assert torch.equal(getattr(after, name), getattr(before, name)), name


def _subparsers(parser):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield name, sub
                yield from ((f"{name} {n}", s) for n, s in _subparsers(sub))


def test_every_flag_says_what_it_is_and_its_default():
    import argparse

    from padl.cli import build_parser

    missing, shown = [], 0
    for name, sub in _subparsers(build_parser()):
        for action in sub._actions:
            if action.dest != "help" and not action.help and not isinstance(action, argparse._SubParsersAction):
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
        text = sub.format_help()
        shown += text.count("(default")
    assert missing == []
    assert "(default: 64)" in dict(_subparsers(build_parser()))["bench sim"].format_help()
    assert shown > 40


def test_an_error_after_progress_bars_starts_its_own_line(tmp_path):
    """In a log (stderr not a terminal) the bars end in carriage returns; the error line must not
    continue them."""
    res = subprocess.run([sys.executable, "-m", "padl", "play", "--task-command", "avoid the blue block",
                          "--seconds", "0.2"], capture_output=True)  # bytes: text mode would turn \r into \n
    assert res.returncode == 2
    assert b"\r" in res.stderr  # there were bars before it
    lines = res.stderr.split(b"\n")  # newlines only: a carriage return does not end a line in a log
    last = [line for line in lines if line][-1]
    assert last.startswith(b"padl: error: not understood: 'avoid the blue block'")


def test_the_error_line_tracks_the_stream():
    import io

    from padl.errors import LineTrackingStream

    s = LineTrackingStream(io.StringIO())
    assert not s.mid_line
    s.write("bar 50%\r")
    assert s.mid_line
    s.write("done\n")
    assert not s.mid_line and s.getvalue() == "bar 50%\rdone\n"


def test_eval_coverage_interpolate_and_commands_cli(policies_dir, tmp_path, capsys):
    """The measurement commands end to end on a tiny skill policy (short trajectories)."""
    skill = str(policies_dir / "skill")
    short = ["--control-steps", "4"]  # 4 control steps per trajectory instead of 300
    assert main(["eval", "coverage", "--checkpoint", skill, "--plot", str(tmp_path / "c.png"), *short, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"eps", "coverage", "auc", "per_clip"} <= set(out) and (tmp_path / "c.png").is_file()
    assert out["steps"] == 4
    assert main(["eval", "coverage", "--compare", skill, skill, "--labels", "a", "b", "--plot",
                 str(tmp_path / "cmp.png"), *short, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["auc"]) == {"a", "b"} and out["auc"]["a"] == out["auc"]["b"]
    assert main(["eval", "interpolate", "--checkpoint", skill, "--from", "walk forward", "--to", "sprint",
                 "--steps", "3", "--episodes", "1", *short, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["t"] == [0.0, 0.5, 1.0] and len(out["pelvis_height"]) == 3 and out["control_steps"] == 4
    tsv = tmp_path / "c.tsv"
    tsv.write_text("knock over the red block\tstrike\tred\nface the blue block\tfacing\tblue\n")
    assert main(["eval", "commands", "--file", str(tsv), "--objects", "red,blue"]) == 0
    text = capsys.readouterr().out
    assert "task_accuracy: 1.0" in text and "object_accuracy: 1.0" in text
    assert any(line.split()[:3] == ["strike", "0", "1"] for line in text.splitlines())  # the confusion row


@pytest.mark.parametrize(
    "args, message",
    [
        (["eval", "coverage", "--checkpoint", "{facing}"], "skill policy"),
        (["eval", "coverage", "--checkpoint", "{skill}", "--plot", "x.jpg"], ".png"),
        (["eval", "coverage"], "--checkpoint DIR or --compare"),
        (["eval", "coverage", "--compare", "{skill}", "{skill}", "--embeddings", "-"], "one entry per"),
        (["eval", "interpolate", "--checkpoint", "{skill}", "--from", " ", "--to", "run"], "--from is empty"),
        (["eval", "commands", "--file", "missing.tsv", "--objects", "red"], "missing.tsv"),
    ],
)
def test_measurement_errors_are_one_line(args, message, policies_dir, tmp_path):
    args = [a.format(facing=policies_dir / "facing", skill=policies_dir / "skill") for a in args]
    res = _run(*args, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip() and "Loading weights" not in line]
    assert len(lines) == 1 and lines[0].startswith("padl: error: ") and message in lines[0], res.stderr
    assert list(tmp_path.iterdir()) == []
