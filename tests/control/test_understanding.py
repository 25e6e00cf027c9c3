"""The parser says when it does not understand instead of guessing: a skill alone is a skill,
what no task covers and commands that name no block are refused with a reason."""

from pathlib import Path

import pytest
import yaml

from padl.control.parser import MIN_TASK_CONFIDENCE, CommandParser, ParserBackend

DATA = Path(__file__).resolve().parents[2] / "padl" / "control" / "data"
OBJECTS = ["red", "green", "blue", "orange", "purple"]


def test_a_skill_alone_is_a_skill_for_the_skill_policy(parser):
    for command in ("do a cartwheel", "stand still", "throw a punch"):
        p = parser.parse(command)
        assert (p.task, p.object, p.skill, p.understood) == ("skill", None, command, True)


def test_what_no_task_covers_is_refused_with_a_reason(parser):
    p = parser.parse("run away from the red block")
    assert not p.understood and p.reason.startswith("no task covers 'away from'")
    out = p.to_json()
    assert out["understood"] is False and out["reason"] == p.reason and out["alternatives"] == []


def test_a_command_that_names_no_block_is_ambiguous(parser):
    p = parser.parse("go to the block")
    assert not p.understood and p.reason.startswith("which block?")
    assert len(p.alternatives) == 3 and all(a.startswith("location ") for a in p.alternatives)
    assert parser.parse("go to the block that looks like a fire truck").understood  # a thing names it


class _Flat(ParserBackend):
    """Every task equally likely: no task is clear."""

    def task_scores(self, task_command):
        return {"facing": 0.34, "location": 0.33, "strike": 0.33}

    def object_scores(self, task_command, objects):
        return {o: float(o == "red") for o in objects}


def test_an_unclear_task_is_not_guessed():
    p = CommandParser(OBJECTS, _Flat()).parse("do something with the red block")
    assert 0.34 < MIN_TASK_CONFIDENCE and not p.understood and p.reason.startswith("unclear task: facing (0.34)")
    assert p.alternatives == ["facing red", "location red"]


@pytest.mark.parametrize("name", ["command_eval", "command_heldout"])
def test_every_task_command_of_the_evaluation_sets_stays_understood(parser, name):
    data = yaml.safe_load((DATA / f"{name}.yaml").read_text())
    refused = [c["command"] for c in data["commands"] if not parser.parse(c["command"]).understood
               or parser.parse(c["command"]).task == "skill"]
    assert refused == []


def test_the_refusal_set_is_read_as_written(parser):
    import sys

    sys.path.insert(0, str(DATA.parents[2] / "benchmarks"))
    from command_accuracy import refusal_kind

    data = yaml.safe_load((DATA / "command_refuse.yaml").read_text())
    assert len(data["commands"]) >= 30
    wrong = [(c["command"], refusal_kind(parser.parse(c["command"]))) for c in data["commands"]
             if refusal_kind(parser.parse(c["command"])) != c["expect"]]
    assert wrong == []


def test_play_refuses_a_command_it_does_not_understand_in_one_line(policies_dir, capsys, tmp_path):
    from padl.cli import main

    out = tmp_path / "v.gif"
    assert main(["play", "--task-command", "avoid the blue block", "--policies", str(policies_dir),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == "padl: error: not understood: 'avoid the blue block': no task covers 'avoid': padl's tasks " \
                  "face a block, go to one, or knock one over"
    assert not out.exists()


def test_the_viewer_keeps_its_command_and_shows_why(policies_dir):
    from padl.control.web import WebViewer

    viewer = WebViewer("127.0.0.1", 0, policies_dir)
    try:
        viewer.set_commands(task="go to the red block")
        viewer.set_commands(task="stay away from the green block")
        assert viewer.controller.task_command == "go to the red block"
        assert viewer.status.startswith("**error:** not understood") and "away" in viewer.status
    finally:
        viewer.close()


def test_a_task_command_without_a_skill_walks_and_says_so(policies_dir):
    from padl.control.play import play

    (row,) = play(None, 0.2, 0, "go to the red block", policies_dir=policies_dir, progress=False)["commands"]
    assert row["skill"] == "walk forward" and row["skill_default"] is True
    (row,) = play(None, 0.2, 0, "sprint to the red block", policies_dir=policies_dir, progress=False)["commands"]
    assert row["skill"] == "sprint" and row["skill_default"] is False


@pytest.mark.parametrize("command, skill", [
    ("hit the purple box with your sword", "swing your sword"),
    ("knock over the green block using your feet", "kick"),
    ("go to the red block with your shield raised", "move with your shield raised"),
    ("slash the red pillar with your sword", "slash with your sword"),  # a manner verb already acts
])
def test_an_instrument_becomes_an_action(command, skill):
    from padl.control.parser import split_command

    assert split_command(command)[1] == skill
