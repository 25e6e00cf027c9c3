"""Learning curves of training runs side by side, as a Markdown table.

    python benchmarks/learning_curves.py RUN_DIR [RUN_DIR ...] [--every 100000] [--key episode_steps]

Reads each run's `history.jsonl` (one row per PPO iteration, written by
`padl train` at the end) or, for a run still training, the history in its
`metrics.json` checkpoint, and prints, every `--every` samples, the mean of `--key` over the
iterations within half a window of that point (mean episode length in control steps by default;
`skill_reward`, `task_reward`, ... work too).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def windows(rows: list[dict], key: str, every: int) -> dict[int, float]:
    """{window centre (samples): mean of `key` over the rows within every/2 of it}."""
    out: dict[int, list[float]] = {}
    for r in rows:
        if r.get(key) is None:
            continue
        end = max(1, round(r["samples"] / every)) * every
        out.setdefault(end, []).append(float(r[key]))
    return {k: sum(v) / len(v) for k, v in sorted(out.items())}


def read_history(run: Path) -> list[dict] | None:
    """The run's rows, one per PPO iteration: history.jsonl, else metrics.json's history."""
    path = run / "history.jsonl"
    if path.exists():
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    metrics = run / "metrics.json"
    if metrics.exists():
        return json.loads(metrics.read_text()).get("history", [])
    return None


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--every", type=int, default=100_000)
    parser.add_argument("--key", default="episode_steps")
    args = parser.parse_args()
    curves = {}
    for run in args.runs:
        rows = read_history(run)
        if rows is None:
            continue
        curves[run.name] = windows(rows, args.key, args.every)
    ends = sorted({e for c in curves.values() for e in c})
    print(f"| samples ({args.key}) | " + " | ".join(curves) + " |")
    print("|---" * (len(curves) + 1) + "|")
    for e in ends:
        cells = [f"{c[e]:.3g}" if e in c else "" for c in curves.values()]
        print(f"| {e / 1000:.0f}k | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
