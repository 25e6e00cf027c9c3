import json

import numpy as np
import pytest
import torch

from padl.errors import PadlError
from padl.eval.commands import evaluate_commands, read_tsv
from padl.eval.coverage import coverage_curve, curve_auc, eps_grid, evaluate_coverage
from padl.eval.interpolate import evaluate_interpolation, slerp
from padl.eval.plots import plot_confusion, plot_coverage, plot_interpolation


def test_coverage_by_hand_with_its_edge_cases():
    ref = torch.tensor([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    traj = torch.tensor([[0.0, 0.0], [1.5, 0.0]])  # nearest distances: 0, 0.5, 1.5
    eps = torch.tensor([0.0, 0.49, 0.5, 1.0, 1.5, 2.0])
    got = coverage_curve(ref, traj, eps)
    assert got.tolist() == pytest.approx([1 / 3, 1 / 3, 2 / 3, 2 / 3, 1.0, 1.0])  # a distance equal to eps counts
    assert torch.all(got[1:] >= got[:-1])
    with pytest.raises(PadlError):
        coverage_curve(ref, traj[:0], eps)


def test_coverage_is_monotone_in_eps_on_random_points():
    g = torch.Generator().manual_seed(0)
    ref, traj = torch.randn(50, 7, generator=g), torch.randn(80, 7, generator=g)
    got = coverage_curve(ref, traj, eps_grid())
    assert torch.all(got[1:] >= got[:-1]) and 0 <= got[0] and got[-1] <= 1
    assert float(coverage_curve(ref, ref, torch.zeros(1))) == 1.0  # a clip covers itself at eps 0


def test_curve_auc_is_the_mean_height():
    eps = eps_grid(31)
    assert curve_auc(eps, torch.ones(31)) == pytest.approx(1.0)
    assert curve_auc(eps, eps / eps[-1]) == pytest.approx(0.5)
    with pytest.raises(PadlError):
        curve_auc(torch.zeros(2), torch.ones(2))


def test_slerp_endpoints_and_midpoint():
    g = torch.Generator().manual_seed(1)
    a, b = torch.nn.functional.normalize(torch.randn(2, 16, generator=g), dim=1)
    assert torch.allclose(slerp(a, b, 0.0), a.double()) and torch.allclose(slerp(a, b, 1.0), b.double())
    mid = slerp(a, b, 0.5)
    assert float(mid.norm()) == pytest.approx(1.0)
    assert float(mid @ a.double()) == pytest.approx(float(mid @ b.double()))
    assert torch.allclose(slerp(a, a, 0.3), a.double())  # parallel: no division by zero


def test_interpolation_endpoints_condition_on_the_two_commands(policies_dir, monkeypatch):
    import padl.eval.interpolate as interp
    from padl.embedding.space import SkillSpace

    seen = {}
    real = interp.roll_out

    def spy(loaded, qpos, qvel, latents, *args, **kwargs):
        seen["latents"] = latents
        return real(loaded, qpos, qvel, latents, *args, **kwargs)

    monkeypatch.setattr(interp, "roll_out", spy)
    out = evaluate_interpolation(policies_dir / "skill", "walk forward", "sprint", steps=3, episodes=2, control_steps=4)
    z = SkillSpace.load(None).encode_text(["walk forward", "sprint"]).float()
    lat = seen["latents"]
    assert torch.allclose(lat[0], z[0], atol=1e-6) and torch.allclose(lat[1], z[0], atol=1e-6)
    assert torch.allclose(lat[-1], z[1], atol=1e-6)
    assert out["t"] == [0.0, 0.5, 1.0] and len(out["forward_speed"]) == len(out["fall_rate"]) == 3
    assert all(0 <= f <= 1 for f in out["fall_rate"]) and all(h > 0 for h in out["pelvis_height"])


def test_coverage_of_a_tiny_policy_over_the_built_in_clips(policies_dir, monkeypatch):
    import padl.eval.coverage as coverage
    from padl.eval.rollout import standing_starts

    starts = []
    real = coverage.roll_out

    def spy(loaded, qpos, qvel, *args, **kwargs):
        starts.append((qpos, qvel))
        return real(loaded, qpos, qvel, *args, **kwargs)

    monkeypatch.setattr(coverage, "roll_out", spy)
    out = evaluate_coverage(policies_dir / "skill", steps=5)
    assert out["clips"] == 20 and out["trajectories"] == 61 and len(out["per_clip"]) == 20
    # the start-frame rule: every trajectory starts from the one standing pose, none from its clip's frame
    qpos, qvel = starts[0]
    assert out["start"] == "standing" and torch.equal(qpos, standing_starts(61)[0]) and not qvel.any()
    cov = np.asarray(out["coverage"])
    assert out["eps"][0] == 0.0 and out["eps"][-1] == pytest.approx(0.4) and "m" in out["eps_unit"]
    assert len(cov) == len(out["eps"]) and np.all(np.diff(cov) >= 0) and 0 <= cov[0] <= cov[-1] <= 1 and cov[-1] > 0
    assert 0 <= out["auc"] <= 1 and out["auc_ci"][0] <= out["auc"] <= out["auc_ci"][1]
    # every trajectory holds its standing start, so no curve lies below the standing pose's own
    assert np.all(cov >= np.asarray(out["standing"]["coverage"]) - 1e-4)
    assert all(out["per_clip"][c] >= a - 1e-4 for c, a in out["standing"]["per_clip"].items())
    disc = evaluate_coverage(policies_dir / "skill", steps=5, features="discriminator")
    assert disc["features"] == "discriminator" and disc["eps"][-1] == pytest.approx(3.0) and len(disc["eps"]) == 61
    assert np.all(np.diff(disc["coverage"]) >= 0)
    with pytest.raises(PadlError, match="--features"):
        evaluate_coverage(policies_dir / "skill", steps=2, features="joints")
    with pytest.raises(PadlError, match="skill policy"):
        evaluate_coverage(policies_dir / "facing", steps=2)


def test_plots_are_png_files(tmp_path):
    import imageio.v3 as iio

    curve = {"eps": [0.0, 1.5, 3.0], "coverage": [0.1, 0.4, 0.8], "auc": 0.43}
    paths = [plot_coverage([curve, {**curve, "coverage": [0.0, 0.2, 0.5]}], ["a", "b"], tmp_path / "c.png"),
             plot_interpolation({"from": "walk", "to": "run", "t": [0, 1], "forward_speed": [1, 3],
                                 "pelvis_height": [0.9, 0.85], "fall_rate": [0, 0.5]}, tmp_path / "i.png")]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert iio.imread(p).ndim == 3
    skills = {"clips": ["walk", "run"], "confusion": {"walk": {"walk": 3, "run": 1}, "run": {"walk": 2}},
              "top1": 0.5, "fall_rate": 0.0}
    paths.append(plot_confusion(skills, tmp_path / "s.png"))
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(PadlError):
        plot_coverage([curve], ["a"], tmp_path / "c.jpg")
    with pytest.raises(PadlError):
        plot_confusion(skills, tmp_path / "s.svg")


def test_command_accuracy_and_confusion_from_a_tsv(tmp_path):
    tsv = tmp_path / "cmds.tsv"
    tsv.write_text("# command, task, objects\n"
                   "knock over the red block\tstrike\tred\n"
                   "go to the blue target\tlocation\tblue\n"
                   "face the green block\tfacing\tgreen,blue\n"
                   "walk to the purple block\tstrike\tpurple\n")
    assert [c.objects for c in read_tsv(tsv)] == [("red",), ("blue",), ("green", "blue"), ("purple",)]
    out = evaluate_commands(tsv, ["red", "green", "blue", "purple"])
    assert out["commands"] == 4 and out["task_accuracy"] == 0.75 and out["object_accuracy"] == 1.0
    assert out["task_confusion"]["strike"] == {"strike": 1, "location": 1}
    assert out["object_confusion"]["green"] == {"green": 1}
    bad = tmp_path / "bad.tsv"
    bad.write_text("only a command\n")
    with pytest.raises(PadlError, match="bad.tsv:1"):
        evaluate_commands(bad, ["red"])


def test_the_shipped_command_sets_run_through_it():
    from padl.eval.report import COMMAND_SETS

    root = __import__("pathlib").Path(__file__).resolve().parents[2] / "padl" / "control" / "data"
    for name in COMMAND_SETS:
        out = evaluate_commands(root / name)
        assert out["commands"] > 20 and 0.5 < out["task_accuracy"] <= 1.0, name
        assert sum(sum(row.values()) for row in out["task_confusion"].values()) == out["commands"]


def test_report_on_tiny_policies_links_every_figure(policies_dir, tmp_path):
    import re

    from padl.eval.report import ReportRequest, write_report

    out = write_report(ReportRequest(out=tmp_path / "rep", policies=policies_dir, episodes=1, steps=4,
                                     compare=[(policies_dir / "skill", None, "tiny")]), progress=False)
    page = (tmp_path / "rep" / "index.html").read_text()
    md = (tmp_path / "rep" / "report.md").read_text()
    figures = sorted(p.name for p in (tmp_path / "rep").glob("*.png"))
    assert figures == sorted(set(re.findall(r"<img src='([^']+)'", page)))
    assert figures == sorted(set(re.findall(r"\]\(([^)]+\.png)\)", md)))
    assert {"coverage.png", "coverage_compare.png", "skills.png", "tasks.png", "interpolate_0.png"} <= set(figures)
    assert "padl eval coverage" in md and "mujoco" in md and json.dumps(out)
    assert "## Skill confusion" in md and "padl eval skills" in md and 0 <= out["skills_top1"] <= 1
