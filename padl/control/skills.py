"""Skill-side understanding: whether a skill command is like any motion the dataset holds.

The skill policy acts on whatever latent a command's text gives it. A command like no caption
("fly to the moon", "what is the weather like today") still gives a latent, somewhere between
the skills, and the character then does something nobody asked for. The check compares the
command with every caption of the dataset in the frozen text encoder's space (MiniLM sentence
embeddings, before the skill embedding's trained head): the command is understood when its
nearest caption is at least `SKILL_THRESHOLD` alike (cosine similarity).

The threshold is calibrated on two shipped sets, `data/skill_paraphrases.yaml` (skill commands
for the dataset's motions, none of them a caption) and `data/skill_unknown.yaml` (commands that
are no motion, or a motion no clip shows); `benchmarks/skill_threshold.py` sweeps it and
docs/control.md reports the trade-off.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor

from padl.cache import BoundedDict
from padl.errors import PadlError

SKILL_THRESHOLD = 0.56  # understood at or above this cosine to the nearest caption (benchmarks/skill_threshold.py)
NEAREST = 3  # captions reported with each reading
MAX_CACHED = 1024


@dataclass(frozen=True)
class NearCaption:
    caption: str
    clip: str
    cosine: float

    def to_json(self) -> dict:
        return {"caption": self.caption, "clip": self.clip, "cosine": round(self.cosine, 4)}


@dataclass(frozen=True)
class SkillReading:
    """What the check made of one skill command: understood or not, why not, and its nearest captions."""

    command: str
    understood: bool
    nearest: tuple[NearCaption, ...]
    reason: str | None = None


def nearest_rows(query: Tensor, rows: Tensor, k: int) -> tuple[Tensor, Tensor]:
    """Cosine similarities of one vector (D,) to each row of (C, D), the k largest first:
    -> (values (k,), indices (k,)); k is capped at C."""
    q = torch.nn.functional.normalize(query.double(), dim=-1)
    r = torch.nn.functional.normalize(rows.double(), dim=-1)
    return torch.topk(r @ q, min(k, len(r)))


def refusal_reason(command: str, nearest: NearCaption) -> str:
    return f"no clip is like {command!r} (nearest: {nearest.caption!r}, {nearest.cosine:.2f})"


class SkillVocabulary:
    """The captions (clip, caption) a skill command is compared with, embedded once."""

    def __init__(self, captions: list[tuple[str, str]], encoder, threshold: float = SKILL_THRESHOLD):
        if not captions:
            raise PadlError("the skill check needs at least one caption")
        if not -1.0 <= threshold <= 1.0:
            raise PadlError("the skill threshold is a cosine similarity in [-1, 1]")
        self.captions = list(captions)
        self.encoder = encoder
        self.threshold = float(threshold)
        self._embedded = encoder.encode([text for _, text in self.captions])
        self._cache: BoundedDict[str, SkillReading] = BoundedDict(MAX_CACHED)

    @classmethod
    def from_dataset(cls, dataset: Path | None = None, encoder=None, threshold: float = SKILL_THRESHOLD):
        """Every caption of the dataset's clips (default: the shipped dataset); `encoder`: a MiniLM
        `TextEncoder` to share (default: a new one)."""
        from padl.embedding.text_encoders import make_text_encoder
        from padl.motion.dataset import load_dataset

        data = load_dataset(dataset)
        if encoder is None or encoder.name != "minilm":
            encoder = make_text_encoder("minilm")
        return cls([(clip.id, text) for clip in data.clips for text in clip.captions], encoder, threshold)

    @classmethod
    def for_space(cls, space, threshold: float = SKILL_THRESHOLD):
        """The captions of the dataset a skill space was made on (its config's `dataset`; None:
        the shipped one), sharing the space's text encoder when that is MiniLM."""
        dataset = space.config.get("dataset")
        vocabulary = cls.from_dataset(Path(dataset) if dataset else None, space.text_encoder, threshold)
        clips = sorted({clip for clip, _ in vocabulary.captions})
        if clips != sorted(space.clip_ids):
            raise PadlError("the skill embedding was made on other clips than its dataset's; "
                            "the skill check needs that dataset's captions")
        return vocabulary

    def texts_to_encode(self, command: str) -> list[str]:
        return [] if command in self._cache else [command.strip()]

    def read(self, command: str) -> SkillReading:
        """The check's reading of a skill command (cached per command)."""
        if command not in self._cache:
            text = command.strip()
            values, rows = nearest_rows(self.encoder.encode([text])[0], self._embedded, NEAREST)
            nearest = tuple(NearCaption(self.captions[int(i)][1], self.captions[int(i)][0], float(v))
                            for v, i in zip(values, rows))
            understood = nearest[0].cosine >= self.threshold
            self._cache[command] = SkillReading(text, understood, nearest,
                                                None if understood else refusal_reason(text, nearest[0]))
        return self._cache[command]


def nearest_cosines(vocabulary: SkillVocabulary, commands: list[str]) -> Tensor:
    """(N,) each command's cosine to its nearest caption (the check's score), float64."""
    return torch.tensor([vocabulary.read(c).nearest[0].cosine for c in commands], dtype=torch.float64)


def threshold_curve(known: Tensor, unknown: Tensor, thresholds: Tensor) -> list[dict]:
    """The trade-off of the threshold: for each, the share of `known` scores understood (at or
    above it) and the share of `unknown` scores refused (below it)."""
    if len(known) == 0 or len(unknown) == 0:
        raise PadlError("the threshold curve needs known and unknown commands")
    return [{"threshold": round(float(t), 4),
             "understood": round(float((known >= t).double().mean()), 4),
             "refused": round(float((unknown < t).double().mean()), 4)} for t in thresholds]


def best_threshold(curve: list[dict]) -> float:
    """The threshold with the largest balanced accuracy (mean of understood and refused); of
    several, the middle of the run they form."""
    score = [row["understood"] + row["refused"] for row in curve]
    best = max(score)
    ties = [i for i, s in enumerate(score) if s >= best - 1e-9]
    return curve[ties[len(ties) // 2]]["threshold"]
