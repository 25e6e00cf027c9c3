"""`padl play`: one character among the five coloured blocks, directed by commands, on video.

A script (`--script FILE`, YAML; docs/control.md) is a list of commands, each taking effect
at a time (`at`) or once the command before it succeeded (or ran its `limit` seconds):

    - {at: 0.0, task: "go to the red block", skill: "walk forward"}
    - {task: "knock over the red block"}                  # once at the block; skill unchanged
    - {at: 9.0, skill: "run", blend: ["walk", 0.5]}        # z = slerp(run, walk, 0.5)
    - {at: 12.0, task: "", skill: "do a cartwheel"}        # no task: the skill alone
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import torch
from tqdm import tqdm

from padl.character.layout import QPOS_SIZE, default_qpos
from padl.character.rotations import axis_angle_to_quat
from padl.config import read_yaml
from padl.control.controller import CONTROL_TASKS, Controller, task_towards
from padl.control.parser import CommandParser, check_command, make_backend, plan_clauses
from padl.control.scene_file import Scene, ring_scene, seeded_scene
from padl.control.skills import SkillVocabulary
from padl.env.humanoid_env import compute_fallen, non_foot_mask
from padl.errors import PadlError
from padl.rl.policy import LoadedPolicy, load_policy
from padl.sim import SceneConfig, SimConfig, Simulator, make_simulator
from padl.viz.overlay import draw_caption
from padl.viz.render import RenderConfig, check_video_path, render_qpos, write_video


def default_policies_dir() -> Path:
    from importlib import resources

    return Path(str(resources.files("padl.data") / "checkpoints" / "policies"))


def load_policies(root: Path, device: torch.device | str = "cpu") -> dict[str, LoadedPolicy]:
    """The policies in `root`/skill, `root`/facing, `root`/location, `root`/strike (those present),
    on `device`."""
    found = {t: load_policy(root / t, device) for t in CONTROL_TASKS if (root / t / "model.pt").exists()}
    if not found:
        raise PadlError(f"no task policies in {root} (expected skill/, facing/, location/, strike/ policy folders)")
    for task, policy in found.items():
        if policy.task != task:
            raise PadlError(f"{root / task} holds a {policy.task} policy")
    return found


def standing_qpos(xy: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
    """(N, 2) floor positions and (N,) headings (radians about +z) -> (N, 38) the default
    standing pose at each, float64."""
    qpos = torch.as_tensor(default_qpos(), dtype=torch.float64).repeat(len(heading), 1)
    qpos[:, :2] = xy
    qpos[:, 3:7] = axis_angle_to_quat(torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64), heading.double())
    return qpos


def stand_at_origin(sim: Simulator, scene: Scene | None = None) -> None:
    """Put the (single) character back at its start in its default standing pose: the scene's
    start position and heading (default: the origin, facing +x)."""
    xy, heading = (scene.start_xy, scene.heading_deg) if scene is not None else ((0.0, 0.0), 0.0)
    qpos = standing_qpos(torch.tensor([xy], dtype=torch.float64), torch.tensor([math.radians(heading)]))
    sim.reset(torch.tensor([0]), qpos, torch.zeros(1, QPOS_SIZE - 1))


@dataclass
class ControllerParts:
    """What a controller needs besides its scene, loaded once: the task policies, the skill space,
    the command parser's backend and the skill check (a viewer builds a controller per scene)."""

    policies: dict[str, LoadedPolicy]
    space: object  # padl.embedding.space.SkillSpace
    backend: object  # padl.control.parser.ParserBackend
    skills: SkillVocabulary


def load_controller_parts(policies_dir: Path | None = None, parser: str = "minilm", embedding: Path | None = None,
                          device: torch.device | str = "cpu") -> ControllerParts:
    """The policies in `policies_dir` (default: the shipped ones), the skill space `embedding`
    (default: the shipped one), the parser backend `parser` and the skill check on the space's
    captions. Parser, skill check and skill space share one MiniLM."""
    from padl.embedding.space import SkillSpace

    policies = load_policies(policies_dir or default_policies_dir(), device)
    space = SkillSpace.load(embedding)
    return ControllerParts(policies, space, make_backend(parser, space.text_encoder), SkillVocabulary.for_space(space))


def build_controller(parts: ControllerParts, scene: Scene, backend: str = "mujoco_cpu",
                     routing: bool = True) -> Controller:
    """One character at the scene's start among its blocks, driven by `parts` (routed around
    blocks in the way unless `routing` is off: `padl.control.routing`); the caller closes
    `controller.sim`. `backend`: the physics'."""
    command_parser = CommandParser(scene.names, parts.backend, parts.skills)
    sim = make_simulator(SimConfig(backend=backend, num_envs=1, threads=1), SceneConfig(blocks=scene.blocks))
    try:
        stand_at_origin(sim, scene)
        controller = Controller(sim, parts.policies, command_parser, parts.space, routing=routing)
        controller.scene = scene
        return controller
    except BaseException:
        sim.close()
        raise


def ring_angle(seed: int) -> float:
    """The turn of the default ring (radians) that `seed` draws."""
    return float(torch.empty(1).uniform_(-math.pi, math.pi, generator=torch.Generator().manual_seed(seed)))


def make_controller(policies_dir: Path | None = None, parser: str = "minilm", embedding: Path | None = None,
                    start_angle: float = 0.0, device: torch.device | str = "cpu",
                    backend: str = "mujoco_cpu", scene: Scene | None = None, routing: bool = True) -> Controller:
    """One character standing at the origin among the five blocks (a 3 m ring rotated by
    `start_angle`), or in `scene` (a scene file's blocks, the parser's objects their names, the
    character at its start): `load_controller_parts` then `build_controller`; the caller closes
    `controller.sim`.

    Everything allocated up to here is frozen out of the garbage collector's sight
    (`gc.freeze`): a full collection over the ~0.5M objects of MiniLM, its tokenizer
    and torch took ~0.3 s on the development machine, a stall Python may start on its
    own in the middle of a command in a long-running `padl serve`."""
    import gc

    parts = load_controller_parts(policies_dir, parser, embedding, device)
    controller = build_controller(parts, scene or ring_scene(start_angle), backend, routing)
    gc.freeze()
    return controller


DEFAULT_LIMIT_S = 8.0  # how long a command may run before an untimed entry after it takes over
HOLD_FACING_S = 0.5  # facing counts as done once within its 15 degrees for this long


@dataclass
class ScriptEntry:
    """One command of a script. `at` (s): when it takes effect; None: once the command before it
    succeeded, or after that command's `limit` seconds. `task`: a task command, "" for none (the
    skill policy performs the skill command alone), None to keep the current one; likewise
    `skill` (None keeps it); `blend`: [a second skill command, its weight in [0, 1]]."""

    at: float | None
    task: str | None = None
    skill: str | None = None
    blend: tuple[str, float] | None = None
    limit: float = DEFAULT_LIMIT_S


SCRIPT_KEYS = {"at", "task", "skill", "blend", "limit"}


def parse_script(raw, where: str = "script") -> list[ScriptEntry]:
    """Check a whole script (the YAML list's items) before anything runs."""
    if not isinstance(raw, list) or not raw:
        raise PadlError(f"{where}: a script is a non-empty list of {{at, task, skill, blend, limit}} entries")
    entries, last_at = [], -1.0
    for i, item in enumerate(raw):
        here = f"{where}: entry {i}"
        if not isinstance(item, dict) or not set(item) <= SCRIPT_KEYS:
            raise PadlError(f"{here} is a mapping of {', '.join(sorted(SCRIPT_KEYS))}")
        at = item.get("at", 0.0 if i == 0 else None)
        if at is not None:
            if isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at) or at < 0:
                raise PadlError(f"{here}: 'at' must be a number of seconds >= 0")
            if at < last_at:
                raise PadlError(f"{here}: 'at' {at:g} comes before the entry above ({last_at:g}); keep entries in order")
            last_at = float(at)
        limit = item.get("limit", DEFAULT_LIMIT_S)
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not (0 < limit <= 600):
            raise PadlError(f"{here}: 'limit' must be a number of seconds in (0, 600]")
        for key in ("task", "skill"):
            value = item.get(key)
            if value is not None:
                if not isinstance(value, str):
                    raise PadlError(f"{here}: {key} must be a string")
                if value or key == "skill":
                    check_command(value)
        blend = item.get("blend")
        if blend is not None:
            ok = isinstance(blend, list) and len(blend) == 2 and isinstance(blend[0], str)
            ok = ok and isinstance(blend[1], (int, float)) and not isinstance(blend[1], bool) and 0 <= blend[1] <= 1
            if not ok:
                raise PadlError(f"{here}: blend is [skill command, weight in [0, 1]]")
            check_command(blend[0])
        if item.get("task") is None and item.get("skill") is None and blend is None:
            raise PadlError(f"{here} changes nothing: give a task, a skill or a blend")
        entries.append(ScriptEntry(None if at is None else float(at), item.get("task"), item.get("skill"),
                                   (blend[0], float(blend[1])) if blend else None, float(limit)))
    first = entries[0]
    if first.task is None and not first.skill:
        raise PadlError(f"{where}: the first entry needs a task command or a skill command")
    return entries


def load_script(path: Path) -> list[ScriptEntry]:
    return parse_script(read_yaml(path, "script"), str(path))


def command_done(task: str, state, k: int | None, fall_height: float = 0.3) -> bool:
    """Whether the command's task is done in `state` (the single character): facing within its
    15 degrees, location within 1 m, strike the block tipped; the skill task is never done
    early (it succeeds by not falling until its command ends, `fallen`)."""
    if task == "skill":
        return False
    goal, view = task_towards(task, state, k)
    return bool(goal.success(view)[0])


def fallen(state, non_foot: torch.Tensor, fall_height: float = 0.3, contact_height: float = 0.15) -> bool:
    """The training rule's fall test for the single character: the pelvis below `fall_height`,
    or a non-foot body on the floor while some non-foot body is below `contact_height`."""
    return bool(compute_fallen(state.root_pos[:, 2], state.body_contact, non_foot, fall_height, True,
                               state.body_pos[..., 2], contact_height)[0])


@dataclass
class Segment:
    """One command while it ran: what the controller did and how it went."""

    task: str
    object: str | None
    skill: str
    start_s: float
    end_s: float | None = None
    success: bool = False
    fell: bool = False
    done_at_s: float | None = None
    skill_default: bool = False  # the skill is DEFAULT_SKILL: neither command gave one

    def to_json(self) -> dict:
        seconds = (self.done_at_s if self.done_at_s is not None else self.end_s or self.start_s) - self.start_s
        return {"task": self.task, "object": self.object, "skill": self.skill, "success": self.success,
                "seconds": round(seconds, 4), "skill_default": self.skill_default}


NOTE_SHOWN_S = 3.0  # how long the video's caption shows a command that was not understood


def caption_lines(controller: Controller, segment: Segment | None, note: str | None = None) -> list[str]:
    lines = [f"task: {controller.task_command or '(none: the skill alone)'}",
             f"skill: {segment.skill if segment else controller.skill_command or ''}"]
    if segment is not None:
        target = f"{segment.task} {segment.object}" if segment.object else segment.task
        around = f" (around {controller.last_detour})" if controller.last_detour else ""
        lines.append(f"-> {target}{around}" + ("  done" if segment.done_at_s is not None else ""))
    if note is not None:
        lines.append(note)
    return lines


DEFAULT_SECONDS = 10.0  # how long commands given alone run


def script_seconds(script: list[ScriptEntry]) -> float:
    """The longest a script can run: each entry starts at its `at`, or at the latest once the one
    before ran its `limit`; the script ends at the latest when its last entry ran its limit."""
    start = end = 0.0
    for i, entry in enumerate(script):
        start = entry.at if entry.at is not None else (start + script[i - 1].limit if i else 0.0)
        end = max(end, start + entry.limit)
    return end


def play(out: Path | None, seconds: float | None, seed: int = 0, task_command: str | None = None,
         skill_command: str | None = None, script: list[ScriptEntry] | None = None, policies_dir: Path | None = None,
         parser: str = "minilm",
         embedding: Path | None = None, render: RenderConfig | None = None, progress: bool = True,
         captions: bool = True, device: torch.device | str = "cpu", backend: str = "mujoco_cpu",
         scene: Scene | None = None, routing: bool = True) -> dict:
    """Simulate, render and write `out` (None: no video); -> {"commands": [{"task", "object",
    "skill", "success", "seconds"}, ...], "video": path or None}, one row per command in the
    order they ran. Success: facing held within 15 degrees for 0.5 s, location within 1 m,
    strike the block tipped, each at any time while the command ran; a skill alone: no fall
    while it ran. `seconds`: how long the command ran, or until it succeeded. A script ends once
    its last command succeeded or ran its `limit` (or at `seconds`, default: as long as the script
    can run); commands given alone run for `seconds` (default 10). `scene`: a scene file's
    blocks and start, the start moved by `seed` unless it is 0 (`seeded_scene`; default: the
    ring, turned by an angle drawn from `seed`)."""
    # a compound task command ("go to the red block, then knock over the blue one") is a plan:
    # one step per clause, each until it succeeds or DEFAULT_LIMIT_S passes
    steps = len(plan_clauses(task_command)) if script is None and task_command else 1
    if seconds is None:
        seconds = (min(600.0, script_seconds(script)) if script is not None
                   else min(600.0, DEFAULT_LIMIT_S * steps) if steps > 1 else DEFAULT_SECONDS)
    if not (0 < seconds <= 600):
        raise PadlError("--seconds must be in (0, 600]")
    if out is not None:
        check_video_path(out)
    stop_when_done = script is not None or steps > 1
    if script is None and steps == 1:
        if not task_command and not skill_command:
            raise PadlError("give --task-command and/or --skill-command, or --script FILE")
        script = parse_script([{"task": task_command or "", "limit": seconds,
                                **({"skill": skill_command} if skill_command else {})}], "command")
    if not 0 <= seed < 2**63:
        raise PadlError("--seed must be in [0, 2^63)")
    if progress:
        print("play: loading the policies, the parser and the skill embedding", file=sys.stderr, flush=True)
    torch.manual_seed(seed)
    if scene is not None:
        scene = seeded_scene(scene, seed)
    controller = make_controller(policies_dir, parser, embedding, ring_angle(seed), device, backend, scene, routing)
    sim = controller.sim
    if script is None:  # the plan's clauses, their pronouns resolved by the parser
        try:
            script = parse_script([{"task": s.command, "limit": DEFAULT_LIMIT_S,
                                    **({"skill": skill_command} if skill_command else {})}
                                   for s in controller.parser.parse_plan(task_command)], "command")
        except BaseException:
            sim.close()
            raise
    frames, texts, segments = [], [], []
    notes: list[dict] = []  # commands not understood, and what was kept instead
    hold = max(1, round(HOLD_FACING_S / sim.control_dt))
    non_foot = non_foot_mask(sim.layout)
    with sim:
        steps = max(1, round(seconds / sim.control_dt))
        pending = list(script)
        current: ScriptEntry | None = None
        entry_start, within = 0.0, 0
        frames.append(sim.full_qpos(0))
        texts.append([])
        for i in tqdm(range(steps), desc="play: simulating", unit="step", leave=False, disable=not progress):
            t = i * sim.control_dt
            seg = segments[-1] if segments else None
            while pending and _due(pending[0], t, current, entry_start, seg):
                current, entry_start = pending.pop(0), t
                for note in controller.set_commands(current.task, current.skill, current.blend):
                    notes.append({"at": round(t, 4), "note": note})
                    if progress:
                        print(f"play: at {t:.1f} s: {note}", file=sys.stderr, flush=True)
                if seg is not None and seg.end_s is None:
                    seg.end_s = t
                seg, within = None, 0
            if stop_when_done and not pending and current is not None and seg is not None and (
                    (seg.success and seg.task != "skill") or t - entry_start >= current.limit - 1e-9):
                steps = i
                break
            step = controller.step()
            if seg is None or (step.task, step.object, step.skill) != (seg.task, seg.object, seg.skill):
                if seg is not None and seg.end_s is None:
                    seg.end_s = t
                seg = Segment(step.task, step.object, step.skill, t, skill_default=controller.skill_is_default)
                segments.append(seg)
            k = None if step.object is None else sim.object_names.index(step.object)
            seg.fell |= fallen(step.state, non_foot)
            if seg.done_at_s is None and command_done(step.task, step.state, k):
                within += 1
                if step.task != "facing" or within >= hold:
                    seg.done_at_s, seg.success = t + sim.control_dt, True
            elif step.task == "facing":
                within = 0
            frames.append(sim.full_qpos(0))
            shown = [n["note"] for n in notes if t - n["at"] < NOTE_SHOWN_S]
            texts.append(caption_lines(controller, seg, shown[-1] if shown else None) if captions else [])
        for seg in segments:
            if seg.end_s is None:
                seg.end_s = steps * sim.control_dt
            if seg.task == "skill":
                seg.success = not seg.fell
        if out is not None:
            images = render_qpos(sim.model, frames, render or RenderConfig())
            if captions:
                images = (draw_caption(image, lines) for image, lines in zip(images, texts))
            images = tqdm(images, total=len(frames), desc="play: rendering", unit="frame", leave=False,
                          disable=not progress)
            write_video(images, out, 1.0 / sim.control_dt)
    return {"commands": [s.to_json() for s in segments], "notes": notes,
            "video": str(out.resolve()) if out is not None else None}


def _due(entry: ScriptEntry, t: float, current: ScriptEntry | None, started: float, seg: Segment | None) -> bool:
    """Whether the next script entry takes effect at time `t`."""
    if entry.at is not None:
        return entry.at <= t + 1e-9
    if current is None:
        return True
    return (seg is not None and seg.success) or t - started >= current.limit - 1e-9
