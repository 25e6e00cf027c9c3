"""Task-command accuracy: the parser's task and object against what a person meant, with the
confusion tables of both.

Files: tab-separated lines `command<TAB>task<TAB>object[,object]` (the objects a reading may
name, any of them right; empty: no object; lines starting with # are comments), or the YAML
evaluation sets of `padl/control/data/`: `commands: [{command, task, object}]`, refusal sets
(`commands: [{command, expect}]`: the wanted reading is skill, unknown_skill (a skill alone
that no clip is like), unsupported or ambiguous; the parser's is its refusal kind, `task` where
it took the command as a task), and plan sets
(`plans: [{command, steps: [[task, object], ...]}]`, one row per step; a missing step reads
"none")."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from padl.config import read_yaml
from padl.control.parser import CommandParser, make_backend
from padl.control.skills import SkillVocabulary
from padl.errors import PadlError

MAX_ROWS = 100_000
NONE = "none"


@dataclass
class CommandCase:
    command: str
    task: str
    objects: tuple[str, ...]  # the acceptable objects; () for none
    kind: str = "task"  # task | refusal | plan step (with its index)
    step: int = 0


def read_tsv(path: Path) -> list[CommandCase]:
    cases = []
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PadlError(f"{path}: cannot read ({exc.__class__.__name__})") from None
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        parts = line.split("\t")
        if len(parts) not in (2, 3) or not parts[0].strip() or not parts[1].strip():
            raise PadlError(f"{path}:{number}: want command<TAB>task<TAB>object[,object]")
        objects = tuple(o.strip().lower() for o in (parts[2] if len(parts) == 3 else "").split(",") if o.strip())
        cases.append(CommandCase(parts[0].strip(), parts[1].strip().lower(), objects))
        if len(cases) > MAX_ROWS:
            raise PadlError(f"{path}: more than {MAX_ROWS} commands")
    return cases


def read_cases(path: Path) -> tuple[list[CommandCase], list[str] | None]:
    """The cases of a .tsv or .yaml file, and the scene objects a YAML set names (None for TSV)."""
    path = Path(path)
    if path.suffix.lower() == ".tsv":
        return read_tsv(path), None
    data = read_yaml(path)
    if not isinstance(data, dict) or not ("commands" in data or "plans" in data):
        raise PadlError(f"{path}: want a .tsv file or a YAML set with commands: or plans:")
    objects = data.get("objects")
    cases = []
    try:
        for item in data.get("commands") or []:
            if "expect" in item:
                cases.append(CommandCase(str(item["command"]), str(item["expect"]), (), "refusal"))
            else:
                obj = item.get("object")
                cases.append(CommandCase(str(item["command"]), str(item["task"]), (str(obj),) if obj else ()))
        for item in data.get("plans") or []:
            for k, (task, obj) in enumerate(item["steps"]):
                cases.append(CommandCase(str(item["command"]), str(task), (str(obj),) if obj else (), "plan", k))
    except (KeyError, TypeError, ValueError, AttributeError):
        raise PadlError(f"{path}: a command needs command and task (or expect); a plan, steps of [task, object]") from None
    return cases, list(objects) if isinstance(objects, list) else None


def refusal_kind(parsed) -> str:
    """What the parser made of a command it should not take as a task: skill, unknown_skill (a
    skill alone the skill check refused), unsupported, ambiguous, unclear, or task (it took it
    as a task: wrong)."""
    if parsed.task == "skill":
        return "skill" if parsed.understood else "unknown_skill"
    if parsed.understood:
        return "task"
    return parsed.refusal


def _reading(parser: CommandParser, case: CommandCase, plans: dict) -> tuple[str, str]:
    """(task, object) the parser reads for one case."""
    if case.kind == "plan":
        if case.command not in plans:
            plans[case.command] = parser.parse_plan(case.command)
        steps = plans[case.command]
        if case.step >= len(steps):
            return NONE, NONE
        return steps[case.step].task, steps[case.step].object or NONE
    got = parser.parse(case.command)
    if case.kind == "refusal":
        return refusal_kind(got), NONE
    return got.task, got.object or NONE


def evaluate_commands(path: Path, objects: list[str] | None = None, parser: str = "minilm") -> dict:
    """-> {"commands", "task_accuracy", "object_accuracy", "task_confusion": {want: {read: n}},
    "object_confusion": {want: {read: n}}}; object accuracy counts the cases that name objects."""
    cases, named = read_cases(path)
    objects = objects or named
    if not objects:
        raise PadlError("give --objects red,green,... (a .tsv file names none)")
    if not cases:
        raise PadlError(f"{path}: no commands")
    backend = make_backend(parser)
    skills = SkillVocabulary.from_dataset(None, getattr(backend, "encoder", None))
    command_parser = CommandParser([o.lower() for o in objects], backend, skills)
    task_conf: dict[str, dict[str, int]] = {}
    obj_conf: dict[str, dict[str, int]] = {}
    task_right = obj_right = obj_cases = 0
    plans: dict = {}
    for case in cases:
        task, obj = _reading(command_parser, case, plans)
        row = task_conf.setdefault(case.task, {})
        row[task] = row.get(task, 0) + 1
        task_right += task == case.task
        want_obj = case.objects[0] if case.objects else NONE
        if case.objects:
            obj_cases += 1
            obj_right += obj in case.objects
            want_obj = obj if obj in case.objects else case.objects[0]
        row = obj_conf.setdefault(want_obj, {})
        row[obj] = row.get(obj, 0) + 1
    return {
        "file": str(path), "parser": parser, "commands": len(cases),
        "task_accuracy": round(task_right / len(cases), 4),
        "object_accuracy": round(obj_right / obj_cases, 4) if obj_cases else None,
        "task_confusion": task_conf, "object_confusion": obj_conf,
    }


def confusion_lines(table: dict[str, dict[str, int]], title: str) -> list[str]:
    """A confusion table as text rows: wanted down, read across."""
    reads = sorted({r for row in table.values() for r in row})
    width = max([len(title), *map(len, table), *map(len, reads)]) + 1
    lines = [title.ljust(width) + "".join(r.rjust(width) for r in reads)]
    for want in sorted(table):
        lines.append(want.ljust(width) + "".join(str(table[want].get(r, 0)).rjust(width) for r in reads))
    return lines
