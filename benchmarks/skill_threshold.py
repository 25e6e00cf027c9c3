"""The skill check's threshold: how many skill commands it understands, how many commands
that are no motion (or one no clip shows) it refuses, as the threshold moves.

    python benchmarks/skill_threshold.py [--low 0.30] [--high 0.70] [--step 0.01]

Known commands: every caption of the shipped dataset, plus padl/control/data/skill_paraphrases.yaml;
unknown: padl/control/data/skill_unknown.yaml. Scores are each command's cosine to its nearest
caption in MiniLM's space (`padl.control.skills`). Prints one JSON object: the curve, the
threshold of the largest balanced accuracy, the shipped SKILL_THRESHOLD and the rates at it.
The whole parser's reading of the same sets (task-side refusals included) is
`padl eval commands --file padl/control/data/skill_unknown.yaml`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
import yaml

from padl.control.skills import SKILL_THRESHOLD, SkillVocabulary, best_threshold, nearest_cosines, threshold_curve

DATA = Path(__file__).resolve().parents[1] / "padl" / "control" / "data"


def commands(name: str) -> list[str]:
    return [c["command"] for c in yaml.safe_load((DATA / name).read_text())["commands"]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--low", type=float, default=0.30)
    ap.add_argument("--high", type=float, default=0.70)
    ap.add_argument("--step", type=float, default=0.01)
    args = ap.parse_args()
    vocabulary = SkillVocabulary.from_dataset()
    captions = [text for _, text in vocabulary.captions]
    paraphrases, unknown = commands("skill_paraphrases.yaml"), commands("skill_unknown.yaml")
    known_scores = nearest_cosines(vocabulary, captions + paraphrases)
    unknown_scores = nearest_cosines(vocabulary, unknown)
    steps = int(round((args.high - args.low) / args.step)) + 1
    curve = threshold_curve(known_scores, unknown_scores, torch.linspace(args.low, args.high, steps))
    at = threshold_curve(nearest_cosines(vocabulary, paraphrases), unknown_scores, torch.tensor([SKILL_THRESHOLD]))[0]
    print(json.dumps({"known": len(known_scores), "paraphrases": len(paraphrases), "unknown": len(unknown),
                      "best_threshold": best_threshold(curve), "shipped_threshold": SKILL_THRESHOLD,
                      "paraphrases_understood": at["understood"], "unknown_refused": at["refused"],
                      "curve": curve}, indent=1))


if __name__ == "__main__":
    main()
