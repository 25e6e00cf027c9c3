"""The skill check: skill commands like no clip are refused with their nearest captions, on the
shipped calibration sets and through the parser, `command parse`, the controller and play."""

import json
from pathlib import Path

import pytest
import torch
import yaml

from padl.control.controller import DEFAULT_SKILL, Controller
from padl.control.parser import CommandParser, make_backend
from padl.control.skills import (
    SKILL_THRESHOLD,
    SkillVocabulary,
    best_threshold,
    nearest_cosines,
    nearest_rows,
    threshold_curve,
)
from padl.errors import PadlError
from padl.motion.dataset import load_dataset

DATA = Path(__file__).resolve().parents[2] / "padl" / "control" / "data"
OBJECTS = ["red", "green", "blue", "orange", "purple"]


def _commands(name: str) -> list[dict]:
    return yaml.safe_load((DATA / name).read_text())["commands"]


def test_nearest_rows_are_the_largest_cosines_in_order():
    rows = torch.tensor([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0], [-1.0, 0.0]])
    values, index = nearest_rows(torch.tensor([3.0, 1.0]), rows, 3)
    by_hand = [float(torch.dot(r, torch.tensor([3.0, 1.0])) / (r.norm() * torch.tensor([3.0, 1.0]).norm())) for r in rows]
    order = sorted(range(4), key=lambda i: -by_hand[i])[:3]
    assert index.tolist() == order
    assert values.tolist() == pytest.approx([by_hand[i] for i in order])
    assert len(nearest_rows(torch.ones(2), rows[:2], 5)[0]) == 2  # k capped at the rows


def test_threshold_curve_and_its_best_point():
    known, unknown = torch.tensor([0.9, 0.8, 0.6]), torch.tensor([0.2, 0.5, 0.7])
    curve = threshold_curve(known, unknown, torch.tensor([0.4, 0.55, 0.65, 0.85]))
    assert [(r["understood"], r["refused"]) for r in curve] == [
        (1.0, pytest.approx(1 / 3, abs=1e-4)), (1.0, pytest.approx(2 / 3, abs=1e-4)),
        (pytest.approx(2 / 3, abs=1e-4), pytest.approx(2 / 3, abs=1e-4)), (pytest.approx(1 / 3, abs=1e-4), 1.0)]
    assert best_threshold(curve) == 0.55
    # a run of equally good thresholds: its middle
    flat = threshold_curve(torch.tensor([0.9]), torch.tensor([0.1]), torch.tensor([0.2, 0.3, 0.4, 0.5, 0.6]))
    assert best_threshold(flat) == 0.4
    with pytest.raises(PadlError):
        threshold_curve(torch.tensor([]), unknown, torch.tensor([0.5]))


def test_the_shipped_sets_are_large_and_written_apart_from_the_captions():
    captions = {t for clip in load_dataset().clips for t in clip.captions}
    paraphrases, unknown = _commands("skill_paraphrases.yaml"), _commands("skill_unknown.yaml")
    assert len(paraphrases) >= 40 and len(unknown) >= 40
    assert not captions & {c["command"] for c in paraphrases}
    clips = {clip.id for clip in load_dataset().clips}
    assert {c["clip"] for c in paraphrases} == clips  # every clip has paraphrases


def test_paraphrases_are_understood_and_non_motion_commands_refused(parser):
    paraphrases = [c["command"] for c in _commands("skill_paraphrases.yaml")]
    unknown = [c["command"] for c in _commands("skill_unknown.yaml")]
    read = [parser.parse(c) for c in paraphrases]
    assert all(p.task == "skill" for p in read)
    assert sum(p.understood for p in read) / len(read) >= 0.9
    refused = [not parser.parse(c).understood for c in unknown]  # by the skill check or the task side
    assert sum(refused) / len(refused) >= 0.9
    # the skill check alone, at the shipped threshold, on the same sets
    curve = threshold_curve(nearest_cosines(parser.skills, paraphrases), nearest_cosines(parser.skills, unknown),
                            torch.tensor([SKILL_THRESHOLD]))[0]
    assert curve["understood"] >= 0.9 and curve["refused"] >= 0.9


def test_the_shipped_threshold_is_the_calibrated_one(parser):
    captions = [text for _, text in parser.skills.captions]
    known = nearest_cosines(parser.skills, captions + [c["command"] for c in _commands("skill_paraphrases.yaml")])
    unknown = nearest_cosines(parser.skills, [c["command"] for c in _commands("skill_unknown.yaml")])
    curve = threshold_curve(known, unknown, torch.linspace(0.3, 0.7, 41))
    assert best_threshold(curve) == pytest.approx(SKILL_THRESHOLD, abs=1e-6)


def test_a_skill_like_no_clip_is_refused_with_its_nearest_captions(parser):
    out = parser.parse("fly to the moon").to_json()
    assert out["task"] == "skill" and out["understood"] is False and out["skill_understood"] is False
    nearest = out["skill_nearest"]
    assert len(nearest) == 3 and [n["cosine"] for n in nearest] == sorted((n["cosine"] for n in nearest), reverse=True)
    assert nearest[0]["cosine"] < SKILL_THRESHOLD
    assert out["reason"] == f"no clip is like 'fly to the moon' (nearest: '{nearest[0]['caption']}', {nearest[0]['cosine']:.2f})"
    assert out["alternatives"] == [n["caption"] for n in nearest]
    captions = {(clip.id, t) for clip in load_dataset().clips for t in clip.captions}
    assert all((n["clip"], n["caption"]) in captions for n in nearest)
    known = parser.parse("sprint forward").to_json()
    assert known["understood"] and known["skill_understood"] and known["skill_nearest"][0]["clip"] == "run"
    assert "reason" not in known and "skill_reason" not in known


def test_a_task_whose_manner_no_clip_shows_keeps_its_task(parser):
    parsed = parser.parse("shield bash the blue block")
    assert parsed.understood and (parsed.task, parsed.object) == ("strike", "blue")
    assert parsed.skill is None and parsed.skill_understood is False
    assert parsed.skill_reason.startswith("no clip is like 'shield bash'")
    assert parser.parse("sprint to the red block").skill == "sprint"


def test_without_a_skill_check_every_skill_is_taken():
    out = CommandParser(OBJECTS).parse("fly to the moon").to_json()
    assert out["understood"] and "skill_nearest" not in out


def test_the_vocabulary_refuses_bad_settings():
    with pytest.raises(PadlError, match="at least one caption"):
        SkillVocabulary([], None)
    with pytest.raises(PadlError, match=r"\[-1, 1\]"):
        SkillVocabulary([("walk", "walk forward")], make_backend("minilm").encoder, threshold=1.5)


def test_command_parse_json_reports_the_skill_check(monkeypatch, capsys):
    import io
    import sys

    from padl.cli import main

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"fly to the moon\nwalk like a zombie\n")))
    assert main(["command", "parse", "--objects", "red,green,blue", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [line["understood"] for line in lines] == [False, True]
    assert lines[0]["reason"].startswith("no clip is like 'fly to the moon'")
    assert lines[1]["skill_nearest"][0] == {"caption": "walk like a zombie", "clip": "zombie_walk", "cosine": 1.0}


def test_the_controller_keeps_the_current_skill_when_a_new_one_is_not_understood(policies_dir, parser):
    from padl.embedding.space import SkillSpace
    from padl.rl.policy import load_policy
    from padl.sim import SceneConfig, SimConfig, make_simulator
    from padl.sim.scene import ring_layout

    policies = {t: load_policy(policies_dir / t) for t in ("skill", "location")}
    with make_simulator(SimConfig(num_envs=1, threads=1), SceneConfig(blocks=ring_layout(OBJECTS, 3.0))) as sim:
        ctl = Controller(sim, policies, parser, SkillSpace.load())
        assert ctl.set_commands("go to the red block", "jog forward") == []
        notes = ctl.set_commands(skill_command="fly to the moon")
        assert len(notes) == 1 and notes[0].endswith("keeping the skill 'jog forward'")
        assert ctl.current()[2] == "jog forward"
        notes = ctl.set_commands("go to the green block while breathing fire")
        assert len(notes) == 1 and "breathing fire" in notes[0]
        assert ctl.current()[:3] == ("location", "green", "jog forward")
        notes = ctl.set_commands("what is the weather like today")  # a skill alone like no clip: nothing changes
        assert len(notes) == 1 and ctl.task_command == "go to the green block while breathing fire"
        with pytest.raises(PadlError, match="not understood"):
            ctl.set_commands("avoid the red block")  # the task side still refuses
        fresh = Controller(sim, policies, parser, SkillSpace.load())
        fresh.set_commands("go to the red block", "teleport")
        assert fresh.current()[2] == DEFAULT_SKILL


def test_play_keeps_the_skill_and_reports_the_reason(policies_dir, tmp_path, capsys):
    from padl.cli import main

    script = tmp_path / "s.yaml"
    script.write_text('- {task: "", skill: "do a cartwheel", limit: 0.2}\n- {skill: "fly to the moon", limit: 0.2}\n')
    assert main(["play", "--script", str(script), "--policies", str(policies_dir), "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert {c["skill"] for c in summary["commands"]} == {"do a cartwheel"}
    (note,) = summary["notes"]
    assert note["at"] == pytest.approx(0.2, abs=0.05) and "no clip is like 'fly to the moon'" in note["note"]
    assert "no clip is like 'fly to the moon'" in captured.err


def test_eval_commands_scores_skill_refusals():
    from padl.eval.commands import evaluate_commands

    out = evaluate_commands(DATA / "skill_unknown.yaml")
    assert out["task_accuracy"] >= 0.9
    assert out["task_confusion"]["unknown_skill"]["unknown_skill"] >= 0.9 * out["commands"] - 1e-9 - 2
    refuse = evaluate_commands(DATA / "command_refuse.yaml")
    assert refuse["task_confusion"]["unknown_skill"] == {"unknown_skill": 3}
