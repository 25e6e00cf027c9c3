"""`padl report`: every measurement that applies to a set of policies, as one HTML page and one
Markdown file with their figures, tables, the commands that reproduce them, software versions
and the machine."""

from __future__ import annotations

import html
import json
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

from padl.errors import PadlError
from padl.eval.commands import evaluate_commands
from padl.eval.coverage import caption_runs, coverage_result, evaluate_coverage
from padl.eval.interpolate import evaluate_interpolation
from padl.eval.plots import plot_bars, plot_confusion, plot_coverage, plot_interpolation
from padl.eval.rollout import CONTROL_STEPS
from padl.eval.skills import skills_result

TASKS = ("skill", "facing", "location", "strike")
# the last: a skill no clip shows, its latent taken as given
SKILLS = ("walk forward", "jog forward", "run forward", "shield charge forward")
# pairs of the built-in data: walk -> run changes speed, walk -> sneak changes height (stealthy_walk crouches)
INTERPOLATIONS = (("walk forward", "sprint"), ("walk forward", "sneak forward"))
COMMAND_SETS = ("command_eval.yaml", "command_heldout.yaml", "command_refuse.yaml", "command_plans.yaml")


def standard_skill_texts() -> list[str]:
    """The skill commands of the standard measurements: the task skills, the interpolations' ends
    and the default skill of a task command (what `padl embed store` keeps beside a skill space)."""
    from padl.control.controller import DEFAULT_SKILL

    return list(dict.fromkeys([DEFAULT_SKILL, *SKILLS, *(t for pair in INTERPOLATIONS for t in pair)]))


@dataclass
class ReportRequest:
    out: Path
    policies: Path | None = None  # None: the shipped policies
    compare: list[tuple[Path, Path | None, str]] = field(default_factory=list)  # (skill policy, its space, label)
    episodes: int = 32
    device: str = "cpu"
    steps: int = CONTROL_STEPS  # control steps per coverage and interpolation trajectory


def write_report(req: ReportRequest, progress: bool = True) -> dict:
    """Measure, draw and write `req.out`/index.html and report.md. -> a summary of the numbers."""
    from tqdm import tqdm

    from padl.control.play import default_policies_dir
    from padl.rl.evaluate import EvalConditions, evaluate_task

    policies = Path(req.policies) if req.policies else default_policies_dir()
    missing = [t for t in TASKS if not (policies / t / "model.pt").is_file()]
    if missing:
        raise PadlError(f"{policies}: no {', '.join(missing)} policy")
    out = Path(req.out)
    if out.exists() and not out.is_dir():
        raise PadlError(f"{out}: not a folder")
    out.mkdir(parents=True, exist_ok=True)
    control = Path(__file__).resolve().parents[1] / "control" / "data"
    stages = 2 + bool(req.compare) + len(TASKS) * len(SKILLS) + len(INTERPOLATIONS) + len(COMMAND_SETS)
    bar = tqdm(total=stages, desc="report", disable=not progress, leave=False)
    started = time.time()
    sections: list[dict] = []

    def step(label: str) -> None:
        bar.set_postfix_str(label)
        bar.update(1)

    skill = policies / "skill"
    shown = _shown(policies)
    runs = caption_runs(skill, steps=req.steps, device=req.device, same_clips=True)  # one rollout for both sections
    cov = coverage_result(runs)
    plot_coverage([cov], ["skill"], out / "coverage.png")
    step("coverage")
    worst = sorted(cov["per_clip"].items(), key=lambda kv: kv[1])
    eps = cov["eps"]
    at = {e: cov["coverage"][eps.index(e)] for e in (0.1, 0.25, 0.5) if e in eps}
    sections.append({
        "title": "Dataset coverage of the skill policy",
        "text": f"Mean per-point position error in metres (23 points in the heading frame), trajectories from "
                f"the standing pose. Area under the coverage curve (eps in [0, {eps[-1]:g}] m, normalised): "
                f"{cov['auc']:.3f} (95 % interval {cov['auc_ci'][0]:.3f} to {cov['auc_ci'][1]:.3f}) over "
                f"{cov['clips']} clips and {cov['trajectories']} captions; coverage "
                + ", ".join(f"{v:.2f} at {e:g} m" for e, v in at.items())
                + f". The standing pose alone (the start of every trajectory) scores {cov['standing']['auc']:.3f}.",
        "command": f"padl eval coverage --checkpoint {shown}/skill --plot coverage.png --json",
        "figure": "coverage.png",
        "table": (["clip", "AUC", "standing pose alone"],
                  [[c, f"{a:.3f}", f"{cov['standing']['per_clip'][c]:.3f}"] for c, a in worst]),
    })
    summary: dict = {"coverage_auc": cov["auc"], "coverage_auc_ci": cov["auc_ci"]}
    sk = skills_result(runs)
    plot_confusion(sk, out / "skills.png")
    step("skill confusion")
    sections.append({
        "title": "Skill confusion",
        "text": f"The skill policy prompted with each caption from standing; each trajectory's best-covered clip "
                f"is the one whose coverage AUC it raises most above its standing start's. Top-1 (caption's clip = "
                f"best-covered clip) {sk['top1']:.3f} over {sk['trajectories']} captions (by the AUC alone "
                f"{sk['top1_by_auc']:.3f}); fall rate {sk['fall_rate']:.3f}.",
        "command": f"padl eval skills --checkpoint {shown}/skill --plot skills.png --json",
        "figure": "skills.png",
        "table": (["caption's clip", "AUC", "best-covered clip", "gain over standing", "fall rate"],
                  [[c, f"{r['auc']:.3f}", r["best"], f"{r['best_gain']:.3f}", f"{r['fall_rate']:.2f}"]
                   for c, r in sk["per_clip"].items()]),
    })
    summary.update({"skills_top1": sk["top1"], "skills_fall_rate": sk["fall_rate"]})
    if req.compare:
        results = [evaluate_coverage(p, embedding=e, steps=req.steps, device=req.device) for p, e, _ in req.compare]
        labels = [label for _, _, label in req.compare]
        plot_coverage(results, labels, out / "coverage_compare.png")
        step("coverage comparison")
        flags = " ".join(_shown(p) for p, _, _ in req.compare)
        embs = " ".join(_shown(e) if e else "-" for _, e, _ in req.compare)
        sections.append({
            "title": "Coverage: learned skill space against the raw and PCA text latents",
            "text": "Each policy conditioned on the captions' latents of its own space.",
            "command": f"padl eval coverage --compare {flags} --embeddings {embs} --labels {' '.join(labels)} "
                       "--plot coverage_compare.png --json",
            "figure": "coverage_compare.png",
            "table": (["policy", "AUC", "95 % interval"],
                      [[lab, f"{r['auc']:.3f}", f"{r['auc_ci'][0]:.3f} to {r['auc_ci'][1]:.3f}"]
                       for lab, r in zip(labels, results)]),
        })
        summary["compare_auc"] = {lab: r["auc"] for lab, r in zip(labels, results)}

    rows, success = [], {}
    for task in TASKS:
        for text in SKILLS:
            r = evaluate_task(policies / task, req.episodes, 0, EvalConditions(start="standing", skill_text=text),
                              device=req.device)
            rows.append([task, text, f"{r['success_rate']:.2f}", f"{r['fall_rate']:.2f}", f"{r['mean_episode_s']:.1f}"])
            success[f"{task}: {text}"] = r["success_rate"]
            step(f"{task}, {text}")
    plot_bars(success, "success rate", out / "tasks.png")
    sections.append({
        "title": "Task success under the standard conditions",
        "text": f"Standing starts, z = the skill command's text latent, {req.episodes} episodes of 10 s, seed 0.",
        "command": f"padl eval task --checkpoint {shown}/TASK --start standing --skill-text TEXT "
                   f"--episodes {req.episodes} --seed 0 --json",
        "figure": "tasks.png",
        "table": (["policy", "skill command", "success", "fall rate", "mean episode (s)"], rows),
    })
    summary["task_success"] = success

    for k, (a, b) in enumerate(INTERPOLATIONS):
        r = evaluate_interpolation(skill, a, b, control_steps=req.steps, device=req.device)
        name = f"interpolate_{k}.png"
        plot_interpolation(r, out / name)
        step(f"interpolate {a} -> {b}")
        table = [[f"{t:.2f}", f"{v:.2f}", f"{h:.3f}", f"{f:.2f}"]
                 for t, v, h, f in zip(r["t"], r["forward_speed"], r["pelvis_height"], r["fall_rate"])]
        sections.append({
            "title": f"Interpolation: {a!r} to {b!r}",
            "text": "slerp(z_from, z_to, t), standing starts, 8 episodes per t.",
            "command": f"padl eval interpolate --checkpoint {shown}/skill --from {json.dumps(a)} --to {json.dumps(b)} "
                       f"--plot {name} --json",
            "figure": name,
            "table": (["t", "forward speed (m/s)", "pelvis height (m)", "fall rate"], table),
        })
        summary[f"interpolate {a} -> {b}"] = {"forward_speed": r["forward_speed"], "pelvis_height": r["pelvis_height"]}

    rows = []
    for name in COMMAND_SETS:
        r = evaluate_commands(control / name)
        obj = "–" if r["object_accuracy"] is None else f"{r['object_accuracy']:.3f}"
        rows.append([name, str(r["commands"]), f"{r['task_accuracy']:.3f}", obj])
        summary[f"commands {name}"] = {"task": r["task_accuracy"], "object": r["object_accuracy"]}
        step(name)
    sections.append({
        "title": "Command accuracy",
        "text": "The parser's task and object against what a person meant (refusal sets: the wanted "
                "reading is skill, unsupported or ambiguous; plan sets: one row per step).",
        "command": "padl eval commands --file padl/control/data/SET.yaml --json",
        "table": (["set", "rows", "task accuracy", "object accuracy"], rows),
    })
    bar.close()
    meta = _machine()
    meta["wall_s"] = round(time.time() - started, 1)
    (out / "report.md").write_text(_markdown(sections, meta))
    (out / "index.html").write_text(_html(sections, meta))
    return {"out": str(out), "files": sorted(p.name for p in out.iterdir()), **summary, "wall_s": meta["wall_s"]}


def _shown(path: Path) -> str:
    """A path as a command line here would give it: relative to the working folder when inside it."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _machine() -> dict:
    from importlib import metadata

    versions = {}
    for package in ("padl", "torch", "mujoco", "mujoco-mjx", "jax", "sentence-transformers", "numpy"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "not installed"
    return {"python": platform.python_version(), "platform": platform.platform(), "machine": platform.machine(),
            "cores": os.cpu_count(), "versions": versions}


def _markdown(sections: list[dict], meta: dict) -> str:
    lines = ["# padl report", "", "Every number below comes from the command shown with it.", ""]
    for s in sections:
        lines += [f"## {s['title']}", "", s["text"], "", f"    {s['command']}", ""]
        if s.get("figure"):
            lines += [f"![{s['title']}]({s['figure']})", ""]
        head, rows = s["table"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        lines.append("")
    lines += ["## Software and machine", "",
              f"Python {meta['python']} on {meta['platform']} ({meta['machine']}, {meta['cores']} cores); "
              f"the report took {meta['wall_s']} s.", ""]
    lines += [f"- {k} {v}" for k, v in meta["versions"].items()]
    return "\n".join(lines) + "\n"


def _html(sections: list[dict], meta: dict) -> str:
    e = html.escape
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>padl report</title>",
             "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 8px}code{background:#f4f4f4}</style></head><body>",
             "<h1>padl report</h1><p>Every number below comes from the command shown with it.</p>"]
    for s in sections:
        parts.append(f"<h2>{e(s['title'])}</h2><p>{e(s['text'])}</p><p><code>{e(s['command'])}</code></p>")
        if s.get("figure"):
            parts.append(f"<p><img src='{e(s['figure'])}' alt='{e(s['title'])}'></p>")
        head, rows = s["table"]
        parts.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows]
        parts.append("</table>")
    parts.append(f"<h2>Software and machine</h2><p>Python {e(meta['python'])} on {e(meta['platform'])} "
                 f"({e(meta['machine'])}, {meta['cores']} cores); the report took {meta['wall_s']} s.</p><ul>")
    parts += [f"<li>{e(k)} {e(v)}</li>" for k, v in meta["versions"].items()]
    parts.append("</ul></body></html>")
    return "\n".join(parts) + "\n"
