"""Accuracy of the task-command parser on padl's evaluation file.

    python benchmarks/command_accuracy.py [--parser minilm] [--file padl/control/data/command_eval.yaml] [--errors]
    python benchmarks/command_accuracy.py --file padl/control/data/command_plans.yaml [--errors]   # compound commands
    python benchmarks/command_accuracy.py --file padl/control/data/command_refuse.yaml [--errors]  # refusals

Prints one JSON object: task, object and skill-split accuracy (skill: the
skill part, or its absence, matches after lower-casing) and the count; with
`--errors`, every miss on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from padl.control.parser import CommandParser, make_backend
from padl.control.skills import SkillVocabulary
from padl.eval.commands import refusal_kind

DEFAULT_FILE = Path(__file__).resolve().parents[1] / "padl" / "control" / "data" / "command_eval.yaml"


def evaluate(path: Path, backend: str) -> tuple[dict, list[str]]:
    data = yaml.safe_load(path.read_text())
    parser = CommandParser(list(data["objects"]), make_backend(backend))
    if "plans" in data:
        return evaluate_plans(parser, data["plans"], backend)
    if data["commands"] and "expect" in data["commands"][0]:  # refusals: with the skill check
        skills = SkillVocabulary.from_dataset(None, getattr(parser.backend, "encoder", None))
        checked = CommandParser(parser.objects, parser.backend, skills)
        return evaluate_refusals(checked, data["commands"], backend)
    hits = {"task": 0, "object": 0, "skill": 0}
    misses = []
    understood = 0
    for item in data["commands"]:
        got = parser.parse(item["command"])
        understood += got.understood and got.task != "skill"
        want_skill = (item.get("skill") or "").lower() or None
        checks = {"task": got.task == item["task"], "object": got.object == item["object"]}
        checks["skill"] = ((got.skill or "").lower() or None) == want_skill
        for key, ok in checks.items():
            hits[key] += ok
            if not ok:
                misses.append(f"{key}: {item['command']!r} -> {getattr(got, key)!r}, want {item.get(key)!r}")
        if not got.understood or got.task == "skill":
            misses.append(f"understood: {item['command']!r} -> {got.task}, {got.reason}")
    n = len(data["commands"])
    return {"backend": backend, "commands": n, **{f"{k}_accuracy": round(v / n, 4) for k, v in hits.items()},
            "understood": round(understood / n, 4)}, misses


def evaluate_refusals(parser: CommandParser, commands: list[dict], backend: str) -> tuple[dict, list[str]]:
    """Share of commands read as expected (a skill alone, a skill like no clip, unsupported,
    ambiguous), and share not
    taken as a task at all (refused or read as a skill)."""
    right, not_task, misses = 0, 0, []
    for item in commands:
        kind = refusal_kind(parser.parse(item["command"]))
        right += kind == item["expect"]
        not_task += kind != "task"
        if kind != item["expect"]:
            misses.append(f"refuse: {item['command']!r} -> {kind}, want {item['expect']}")
    n = len(commands)
    return {"backend": backend, "commands": n, "expected_accuracy": round(right / n, 4),
            "not_taken_as_task": round(not_task / n, 4)}, misses


def evaluate_plans(parser: CommandParser, plans: list[dict], backend: str) -> tuple[dict, list[str]]:
    """Plan accuracy (every step's task and object, in order) and step accuracy (steps right
    where the plan has the right number of steps, over all steps wanted)."""
    right, steps_right, steps, misses = 0, 0, 0, []
    for item in plans:
        got = [[s.task, s.object] for s in parser.parse_plan(item["command"])]
        want = [list(s) for s in item["steps"]]
        steps += len(want)
        if len(got) == len(want):
            steps_right += sum(g == w for g, w in zip(got, want))
        if got == want:
            right += 1
        else:
            misses.append(f"plan: {item['command']!r} -> {got}, want {want}")
    n = len(plans)
    return {"backend": backend, "plans": n, "plan_accuracy": round(right / n, 4),
            "step_accuracy": round(steps_right / steps, 4)}, misses


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--parser", default="minilm")
    ap.add_argument("--file", type=Path, default=DEFAULT_FILE)
    ap.add_argument("--errors", action="store_true")
    args = ap.parse_args()
    result, misses = evaluate(args.file, args.parser)
    if args.errors:
        print("\n".join(misses), file=sys.stderr)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
