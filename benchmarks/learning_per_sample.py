"""The learning check: does a change to a recipe learn as much per sample, and more per hour?

    python benchmarks/learning_per_sample.py --recipe location [--samples 2000000] [--seeds 0 1]
        [--before-set KEY=VALUE ...] [--after-set KEY=VALUE ...] [--runs runs/learning_check]
        [--init PATH|none] [--episodes 32] [--skill-text "walk forward"] [--before-rate R] [--after-rate R] [--json]

Trains the recipe twice per seed at equal samples, "before" (the recipe with `--before-set`
overrides: the settings as they were) and "after" (with `--after-set`: the change), each a
`padl train` run in RUNS/RECIPE/{before,after}/seedS with a snapshot every quarter of the
samples. A run already there is reused when its config is the one asked for (resumed when it
stopped early, refused when its config differs). The start is `--init`, by default the
recipe's documented start (`padl.rl.recipe.recipe_start`) for the task recipes and from scratch
for the skill recipe.

At each quarter it reads, per run, the mean skill reward and episode length (control steps)
over the history rows of the quarter before it, for task recipes the mean task reward too and
the success rate of
`padl eval task` on that quarter's snapshot (standing starts, `--skill-text`, `--episodes`,
seed 0). It prints one Markdown table: a row per quarter, a column per (variant, seed), then
the wall seconds and samples/s of each run, and at equal wall-clock time (the after run's) the
before run's figures at the samples it had trained by then (the quarter at or above them,
which favours the before run). With `--json`, the same numbers as one JSON object.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from padl.checkpoint import read_checkpoint
from padl.config import config_to_dict
from padl.errors import PadlError, exit_with_error
from padl.rl.config import train_config_from_saved
from padl.rl.recipe import recipe_start, resolve_config
from padl.rl.run_checkpoint import read_history

VARIANTS = ("before", "after")
QUARTERS = (1, 2, 3, 4)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise PadlError(message)


def run_overrides(args: argparse.Namespace, variant: str) -> list[str]:
    """The --set overrides of one variant's runs (the quarter snapshots included)."""
    extra = args.before_set if variant == "before" else args.after_set
    return [*extra, f"snapshot_samples={args.samples // 4}"]


def wanted_config(args: argparse.Namespace, variant: str, seed: int) -> dict:
    cfg = resolve_config(args.recipe, "cpu", run_overrides(args, variant), samples=args.samples, seed=seed)
    return config_to_dict(cfg)


def run_state(run: Path, wanted: dict) -> str:
    """'new' (no run), 'done' (trained to the samples asked), 'stopped' (to resume); a run whose
    config differs from `wanted` is refused."""
    if not (run / "model.pt").is_file():
        return "new"
    saved, tensors, metrics = read_checkpoint(run)
    have = config_to_dict(train_config_from_saved(saved.get("train"), f"{run}/config.yaml"))
    differs = sorted(k for k in set(have) | set(wanted) if have.get(k) != wanted.get(k))
    if differs:
        raise PadlError(f"{run} holds a run with other settings ({', '.join(differs)}); move it or use another --runs")
    return "done" if int(tensors["samples"]) >= wanted["samples"] and "stopped" not in metrics else "stopped"


def train_run(args: argparse.Namespace, variant: str, seed: int, run: Path) -> None:
    state = run_state(run, wanted_config(args, variant, seed))
    if state == "done":
        return
    padl = [sys.executable, "-m", "padl", "train", "--out", str(run), "--json"]
    if state == "stopped":
        cmd = [*padl, "--resume", "--samples", str(args.samples)]
    else:
        run.parent.mkdir(parents=True, exist_ok=True)
        cmd = [*padl, "--recipe", args.recipe, "--samples", str(args.samples), "--seed", str(seed)]
        if args.init is not None:
            cmd += ["--init", str(args.init)]
        for item in run_overrides(args, variant):
            cmd += ["--set", item]
    print(f"learning check: {' '.join(cmd[2:])}", file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def quarter_mean(rows: list[dict], key: str, low: int, high: int) -> float | None:
    values = [r[key] for r in rows if low < r["samples"] <= high and r.get(key) is not None]
    return round(sum(values) / len(values), 4) if values else None


def snapshot_at(run: Path, samples: int) -> Path | None:
    """The run's first snapshot at or past `samples` (the run itself past its last one)."""
    snaps = sorted((int(p.name), p) for p in (run / "snapshots").glob("*") if p.name.isdigit())
    for count, path in snaps:
        if count >= samples:
            return path
    return run if int(read_checkpoint(run)[1]["samples"]) >= samples else None


def success_rate(args: argparse.Namespace, checkpoint: Path) -> float:
    cached = checkpoint / "learning_check_eval.json"
    key = f"{args.skill_text}|{args.episodes}"
    done = json.loads(cached.read_text()) if cached.is_file() else {}
    if key not in done:
        cmd = [sys.executable, "-m", "padl", "eval", "task", "--checkpoint", str(checkpoint), "--start", "standing",
               "--skill-text", args.skill_text, "--episodes", str(args.episodes), "--seed", "0", "--json"]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        done[key] = json.loads(out)["success_rate"]
        cached.write_text(json.dumps(done))
    return done[key]


def measure(args: argparse.Namespace, run: Path, task: str) -> dict:
    """The run's figures at each quarter of the samples, and its wall time."""
    _, tensors, metrics = read_checkpoint(run)
    rows = read_history(run, int(tensors["samples"]))
    out = {"wall_s": metrics.get("wall_s"), "samples": int(tensors["samples"]), "quarters": {}}
    out["samples_per_s"] = round(out["samples"] / out["wall_s"], 1) if out["wall_s"] else None
    for q in QUARTERS:
        high, low = args.samples * q // 4, args.samples * (q - 1) // 4
        fig = {"skill_reward": quarter_mean(rows, "skill_reward", low, high),
               "episode_steps": quarter_mean(rows, "episode_steps", low, high)}
        if task != "skill":
            fig["task_reward"] = quarter_mean(rows, "task_reward", low, high)
            snap = snapshot_at(run, high)
            fig["success"] = success_rate(args, snap) if snap is not None else None
        out["quarters"][q] = fig
    return out


def equal_time_quarter(before: dict, after: dict, samples: int, rates: tuple[float | None, float | None]) -> int:
    """The quarter at or above the samples the before run had trained in the after run's wall time
    (each run's own samples/s, or `rates`' (before, after) where given)."""
    rate_before, rate_after = rates[0] or before["samples_per_s"], rates[1] or after["samples_per_s"]
    reached = after["samples"] / rate_after * rate_before
    for q in QUARTERS:
        if samples * q // 4 >= reached:
            return q
    return QUARTERS[-1]


def samples_label(n: int) -> str:
    return f"{n / 1e6:.2f}M" if n >= 100_000 else str(n)


def table(args: argparse.Namespace, results: dict, task: str) -> str:
    keys = ["skill_reward", "episode_steps"] + (["task_reward", "success"] if task != "skill" else [])
    cols = [(v, s) for v in VARIANTS for s in args.seeds]
    head = "| samples | " + " | ".join(f"{v} s{s}" for v, s in cols) + " |"
    lines = [f"Learning check, recipe {args.recipe}: " + ", ".join(keys) + " per quarter", "", head,
             "|" + "---|" * (len(cols) + 1)]
    fmt = lambda x: "-" if x is None else f"{x:g}"  # noqa: E731
    for q in QUARTERS:
        cells = [" / ".join(fmt(results[v][s]["quarters"][q][k]) for k in keys) for v, s in cols]
        lines.append(f"| {samples_label(args.samples * q // 4)} | " + " | ".join(cells) + " |")
    lines.append("| wall s (samples/s) | " + " | ".join(
        f"{results[v][s]['wall_s']:g} ({results[v][s]['samples_per_s']:g})" for v, s in cols) + " |")
    for s in args.seeds:
        q = equal_time_quarter(results["before"][s], results["after"][s], args.samples,
                               (args.before_rate, args.after_rate))
        before, after = results["before"][s]["quarters"][q], results["after"][s]["quarters"][QUARTERS[-1]]
        lines.append(f"| equal wall time, seed {s} | before @{samples_label(args.samples * q // 4)}: "
                     + " / ".join(fmt(before[k]) for k in keys) + " | after @end: "
                     + " / ".join(fmt(after[k]) for k in keys) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = _Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--recipe", required=True, help="a shipped recipe name or a recipe file")
    parser.add_argument("--samples", type=int, default=2_000_000, help="samples of every run (default 2M)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--before-set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--after-set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--runs", default="runs/learning_check", help="where the runs live (default runs/learning_check)")
    parser.add_argument("--init", help="the start of every run (none: from scratch; default: the recipe's)")
    parser.add_argument("--episodes", type=int, default=32, help="evaluation episodes per snapshot (default 32)")
    parser.add_argument("--skill-text", default="walk forward", help="the evaluations' skill command")
    parser.add_argument("--before-rate", type=float, help="samples/s of the before settings for the equal-time row "
                        "(default: each run's own; give `padl bench train` figures when the runs shared the machine)")
    parser.add_argument("--after-rate", type=float, help="the same for the after settings")
    parser.add_argument("--json", action="store_true", help="print JSON only")
    args = parser.parse_args(argv)
    if args.samples < 4 or args.episodes < 1:
        raise PadlError("--samples must be >= 4 and --episodes >= 1")
    task = resolve_config(args.recipe).task
    if args.init is None:
        start = recipe_start(Path(args.recipe).stem) if task != "skill" else None
        args.init = str(start) if start is not None else None
    elif args.init == "none":
        args.init = None
    root = Path(args.runs) / Path(args.recipe).stem
    for seed in args.seeds:
        for variant in VARIANTS:
            wanted_config(args, variant, seed)  # a bad override fails before any training
    results: dict = {v: {} for v in VARIANTS}
    for seed in args.seeds:
        for variant in VARIANTS:
            run = root / variant / f"seed{seed}"
            train_run(args, variant, seed, run)
            results[variant][seed] = measure(args, run, task)
    if args.json:
        print(json.dumps({"recipe": args.recipe, "samples": args.samples, "init": args.init,
                          "before_set": args.before_set, "after_set": args.after_set,
                          "seeds": args.seeds, "results": results}))
    else:
        print(table(args, results, task))


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as exc:
        exit_with_error(PadlError(f"{' '.join(map(str, exc.cmd[2:5]))} failed (exit {exc.returncode})"))
    except PadlError as exc:
        exit_with_error(exc)
