"""The example scripts in docs/control.md are real scripts: every ```yaml block parses with
`parse_script`, and the parsed entries say what the page says they do."""

import re
from pathlib import Path

import pytest
import yaml

from padl.control.play import DEFAULT_LIMIT_S, parse_script

DOC = Path(__file__).resolve().parents[2] / "docs" / "control.md"


def _yaml_blocks() -> list[str]:
    return re.findall(r"^```yaml\n(.*?)^```", DOC.read_text(encoding="utf-8"), flags=re.MULTILINE | re.DOTALL)


def test_the_page_has_example_scripts():
    blocks = [yaml.safe_load(b) for b in _yaml_blocks()]
    assert len(blocks) >= 2
    items = [item for block in blocks for item in block]
    assert any(item.get("task") == "" for item in items)  # a skill alone
    assert any("blend" in item for item in items)
    assert any("at" not in item for item in items[1:])  # a chained entry


@pytest.mark.parametrize("block", _yaml_blocks())
def test_each_example_parses_as_written(block):
    raw = yaml.safe_load(block)
    entries = parse_script(raw, "docs/control.md")
    assert len(entries) == len(raw)
    for i, (item, entry) in enumerate(zip(raw, entries)):
        assert entry.at == item.get("at", 0.0 if i == 0 else None)  # no `at`: follows the entry before
        assert entry.task == item.get("task")  # "" stays "" (the skill alone), absent is None (keep)
        assert entry.skill == item.get("skill")
        assert entry.limit == item.get("limit", DEFAULT_LIMIT_S)
        if "blend" in item:
            assert entry.blend == (item["blend"][0], float(item["blend"][1]))
        else:
            assert entry.blend is None
    for entry in entries:
        if entry.task == "":
            assert entry.skill  # the skill policy needs a skill command to perform


def _json_blocks() -> list[dict]:
    import json

    text = DOC.read_text(encoding="utf-8")
    return [json.loads(b) for b in re.findall(r"^```json\n(.*?)^```", text, flags=re.MULTILINE | re.DOTALL)]


def _shown_in(shown, got) -> bool:
    """Whether every key and value the page shows is in the parser's answer (numbers to 1e-4)."""
    if isinstance(shown, dict):
        return isinstance(got, dict) and all(k in got and _shown_in(v, got[k]) for k, v in shown.items())
    if isinstance(shown, list):
        return isinstance(got, list) and len(shown) == len(got) and all(map(_shown_in, shown, got))
    if isinstance(shown, float) and isinstance(got, (int, float)):
        return abs(shown - got) < 1e-4
    return shown == got


def test_the_parse_json_examples_are_the_parsers_answers():
    from padl.control.parser import CommandParser, check_command, make_backend
    from padl.control.skills import SkillVocabulary
    from padl.errors import PadlError

    examples = _json_blocks()
    assert len(examples) >= 8
    backend = make_backend("minilm")
    parser = CommandParser(["red", "green", "blue", "orange", "purple"], backend,
                           SkillVocabulary.from_dataset(None, backend.encoder))
    kinds = set()
    for shown in examples:
        if "error" in shown:
            with pytest.raises(PadlError, match=shown["error"]):
                check_command(shown["command"])
            kinds.add("error")
            continue
        got = parser.parse(shown["command"]).to_json()
        got["plan"] = [{"command": s.command, "task": s.task, "object": s.object, "skill": s.skill}
                       for s in parser.parse_plan(shown["command"])]
        assert _shown_in(shown, got), (shown, got)
        kinds.add((got["task"] == "skill", got["understood"], got.get("skill_understood"), len(got["plan"]) > 1))
    assert len(kinds) >= 7  # each kind of answer once
