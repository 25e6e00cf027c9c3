"""Command parser (PADL stage 3): task command -> which policy and which object.

The paper's multiple-choice formulation: one question picks the task among the
policies, one picks the target among the scene's objects, each candidate a
story-like sentence (`task_candidates`, `object_candidates`). Backends answer
both questions and share one interface (`ParserBackend`):

- `hf-mc:/path`: a local Hugging Face `AutoModelForMultipleChoice` directory
  (the paper used BERT fine-tuned on SWAG) scores the candidate sentences;
- `minilm` (default, offline): the task from the command's similarity (MiniLM
  sentence embeddings) to example phrasings of each task; the object from the
  colour tables grounded perceptually (`padl.control.colours`), then a thing
  named in the command (`padl.control.knowledge`), then the encoder.

A sentence that also says how to move is split first (`split_command`):
"sprint to the red block" -> task "go to the red block", skill "sprint".
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import torch

from padl.cache import BoundedDict
from padl.control.colours import colour_table, find_colour, ground_colour
from padl.control.plan import resolve_pronoun, split_plan
from padl.control.skills import NearCaption, SkillVocabulary
from padl.errors import PadlError

TASKS = ("facing", "location", "strike")
TASK_DESCRIPTIONS = {
    "facing": "orient himself to face a specified heading",
    "location": "navigate to a specified destination",
    "strike": "knock over a specified object",
}
MAX_COMMAND_CHARS = 500
MAX_CACHED_COMMANDS = 1024


def task_candidates(command: str) -> tuple[str, list[str]]:
    """The task question: context and one ending per task (in `TASKS` order)."""
    return (f"Bob wants to {command}.",
            [f"This should be easy for him since he possesses the ability to {TASK_DESCRIPTIONS[t]}." for t in TASKS])


def object_candidates(command: str, objects: list[str]) -> tuple[str, list[str]]:
    """The object question: context and one ending per object."""
    return f"Bob wants to {command}.", [f"He starts by turning his attention to the {o} object nearby." for o in objects]


@dataclass
class ParsedCommand:
    command: str
    task: str  # facing, location, strike, or skill (a skill alone: no object, the command its skill)
    object: str | None
    skill: str | None
    task_scores: dict[str, float]
    object_scores: dict[str, float]
    understood: bool = True  # False: the parser will not guess (see `reason`)
    reason: str | None = None
    alternatives: list[str] = field(default_factory=list)  # the likeliest readings, when not understood
    refusal: str | None = None  # why not understood: unsupported, ambiguous, unclear or unknown_skill
    # the skill check's reading of the skill part (`padl.control.skills`), when the parser has one
    skill_nearest: list[NearCaption] = field(default_factory=list)
    skill_understood: bool | None = None  # None: no skill part, or no skill check
    skill_reason: str | None = None  # why the skill part was not understood (then `skill` is None)

    def to_json(self) -> dict:
        out = {"command": self.command, "task": self.task, "object": self.object, "skill": self.skill,
               "understood": self.understood,
               "scores": {"task": {k: round(v, 4) for k, v in self.task_scores.items()},
                          "object": {k: round(v, 4) for k, v in self.object_scores.items()}}}
        if self.skill_understood is not None:
            out["skill_nearest"] = [n.to_json() for n in self.skill_nearest]
            out["skill_understood"] = self.skill_understood
            if not self.skill_understood:
                out["skill_reason"] = self.skill_reason
        if not self.understood:
            out["reason"], out["alternatives"] = self.reason, self.alternatives
        return out


class ParserBackend:
    """Answers the two questions with probabilities over the candidates."""

    def texts_to_encode(self, task_command: str) -> list[str]:
        """Sentences the backend will embed for this command (so a caller can batch them with its own)."""
        return []

    def task_scores(self, task_command: str) -> dict[str, float]:
        raise NotImplementedError

    def object_scores(self, task_command: str, objects: list[str]) -> dict[str, float]:
        raise NotImplementedError

    def names_object(self, task_command: str, objects: list[str]) -> bool:
        """Whether the command says which object: an object's name or a colour word."""
        words = re.findall(r"[a-z]+", task_command.lower())
        return any(o in words for o in objects) or find_colour(task_command) is not None


# --- what the parser will not guess ---------------------------------------------------------
# what no task covers: moving away from, around, over, onto or behind an object, avoiding or not
# touching it, taking, stacking or carrying it
_UNSUPPORTED = re.compile(r"\b(?:away from|avoid|stay away|keep away|don't|do not|never|(?:walk|run|go|move|jog) around|"
                          r"circle|behind|jump over|leap over|climb|pick up|lift|carry|stack|throw the|hide)\b",
                          re.IGNORECASE)
_PRONOUN_OBJECT = re.compile(r"\b(?:it|that one|this one|them)\b", re.IGNORECASE)
MIN_TASK_CONFIDENCE = 0.5  # below this probability of its best task a command is not understood


# --- splitting a combined sentence -------------------------------------------------------
# verbs that only say "go" (no manner of moving); manners of striking, longest first
_GENERIC_GO = {"go", "move", "head", "get", "come", "travel", "navigate", "proceed", "return", "make", "find"}
_MANNER_STRIKE = {"kick", "punch", "slash", "bash", "slam", "stab", "chop", "hack", "headbutt", "shove", "ram",
                  "charge", "tackle", "elbow", "swipe", "cut", "whack", "smack", "body slam", "shoulder charge",
                  "shield bash", "shield charge"}
_MANNER_STRIKE_LONGEST_FIRST = sorted(_MANNER_STRIKE, key=len, reverse=True)
_PLAIN_TURN = {"turn", "rotate", "try", "want", "need", "have", "going", "move"}
_TASK_VERBS = {"face", "look", "watch", "turn", "stare", "gaze", "orient", "rotate", "point", "knock", "topple",
               "hit", "strike", "destroy", "go", "approach", "reach", "head", "attack", "smash", "push", "tip"}
_MANNER_CLAUSE = re.compile(r"^(?P<task>.+?)\s*,?\s+(?P<conn>while|by|using|with)\s+(?:(?:a|an|his|the)\s+)?"
                            r"(?P<skill>.+)$", re.IGNORECASE)
_DESTINATION = re.compile(r"^(?P<verb>[a-z][a-z\- ]*?)\s+(?P<prep>(?:over |up |down |on down |on over |right )?"
                          r"(?:to|towards|toward|into|up to|next to|near)\b)\s*(?P<rest>.*)$", re.IGNORECASE)
_OBJECT_WORDS = r"(block|box|cube|object|target|pillar|one|thing|column|crate|tower|brick)"


def _mentions_object(text: str) -> bool:
    return bool(re.search(rf"\b{_OBJECT_WORDS}\b", text, re.IGNORECASE)) or find_colour(text) is not None


# words that ask politely or sequence, not part of the task or the skill
_FILLER = re.compile(r"^(?:(?:please|now|then|ok|okay|and|so|hey|bob|can you|could you|would you|will you|"
                     r"i want you to|i'd like you to|i would like you to|try to|go ahead and)[\s,]+)+", re.IGNORECASE)


# a bare instrument after "with" / "using" -> the action it performs, phrased as a skill command
_INSTRUMENT = re.compile(r"^(?:your|my|his|her|their)\s+(?P<thing>sword|blade|shield|fists?|arms?|elbows?|feet|foot|legs?|"
                         r"knees?|head)$", re.IGNORECASE)
_INSTRUMENT_ACTIONS = {"sword": "swing your sword", "blade": "swing your sword", "shield": "shield bash",
                       "fist": "throw a punch", "arm": "throw a punch", "elbow": "throw a punch", "foot": "kick",
                       "feet": "kick", "leg": "kick", "knee": "kick", "head": "headbutt"}


def instrument_action(phrase: str) -> str:
    """What "with ..." / "using ..." names, as an action: "your sword" -> "swing your sword", any
    other noun phrase "your shield raised" -> "move with your shield raised"; an action unchanged."""
    m = _INSTRUMENT.match(phrase.strip())
    if m is None:
        if re.match(r"(?:your|my|his|her|their|the|a|an)\b", phrase.strip(), re.IGNORECASE):
            return f"move with {phrase.strip()}"
        return phrase
    thing = m["thing"].lower()
    return _INSTRUMENT_ACTIONS.get(thing, _INSTRUMENT_ACTIONS.get(thing.rstrip("s"), phrase))


def split_command(command: str) -> tuple[str, str | None]:
    """A command that also says how to move -> (task command, skill command or None)."""
    text = " ".join(command.strip().split()).rstrip(" .!?;,")
    text = _FILLER.sub("", text) or text
    m = _MANNER_CLAUSE.match(text)
    if m and _mentions_object(m["task"]) and not _mentions_object(m["skill"]):
        task, inner = split_command(m["task"])  # "slash the block with your sword": both parts are the skill
        skill = m["skill"].rstrip(" .!?;,")
        if not inner and m["conn"].lower() in ("with", "using"):
            skill = instrument_action(skill)  # "hit it with your sword": an action, not a noun phrase
        return task, f"{inner} {m['conn'].lower()} {skill}" if inner else skill
    m = _DESTINATION.match(text)
    if m and not _mentions_object(m["verb"]):  # "send the block crashing to the ground" is no destination
        verb, rest = m["verb"].strip(), m["rest"]
        words = verb.lower().split()
        first_rest = rest.split()[0].lower() if rest.split() else ""
        if first_rest in _TASK_VERBS:  # "spin to face the red block": the task follows
            task = rest
            if words and words[-1] in _PLAIN_TURN:  # "turn to face ...": no manner in "turn"
                return task, None
        else:
            task = f"go {m['prep'].strip()} {rest}".strip()
        generic = bool(words) and words[0] in _GENERIC_GO  # "go", "get close", "come over"
        if words and words[0] in _TASK_VERBS and first_rest not in _TASK_VERBS:
            return text, None  # "look at the red block", "head to the red block"
        return (text, None) if generic else (task, verb)
    lowered = text.lower()
    for verb in _MANNER_STRIKE_LONGEST_FIRST:
        if lowered.startswith(verb + " "):
            rest = re.sub(r"^(?:over|down|at|into)\s+", "", text[len(verb) + 1:], flags=re.IGNORECASE)
            rest = re.sub(r"\s+(?:over|down)$", "", rest, flags=re.IGNORECASE)
            return f"knock over {rest}", verb
    return text, None


# --- the default backend -------------------------------------------------------------------
TASK_EXAMPLES: dict[str, tuple[str, ...]] = {
    "facing": ("face it", "turn to face it", "look at it", "turn towards it", "turn around to face it",
               "orient yourself towards it", "watch it", "keep your eyes on it", "rotate to point at it",
               "stare at it", "glance at it", "pay attention to it", "turn your head toward it",
               "point your body at it", "direct your gaze at it", "observe it"),
    "location": ("go to it", "walk over to it", "move to it", "approach it", "get close to it", "head over to it",
                 "travel to it", "reach it", "run over to it", "stand next to it", "go near it", "come to it",
                 "make your way to it", "navigate to it", "wander over to it", "stroll up to it",
                 "arrive at it", "get to it"),
    "strike": ("knock it over", "topple it", "destroy it", "hit it", "smash it", "strike it", "push it over",
               "attack it", "tip it over", "bash it", "knock it down", "break it", "kick it over", "wreck it",
               "make it fall", "bring it down", "slash it", "punch it"),
}
# "the navy blue block", "that one": the object's noun phrase, which says nothing about the task
_OBJECT_PHRASE = re.compile(rf"\b(the|a|an|that|this)\s+(?:(?!(?:on|at|to|of|in|with|near|by)\b)[a-z\-]+\s+){{0,4}}?"
                            rf"{_OBJECT_WORDS}\b", re.IGNORECASE)


_MAX_THING_WORDS = 24  # words of a command searched for lexicon things (bounds the work per command)


class MiniLMBackend(ParserBackend):
    def __init__(self, encoder=None, temperature: float = 0.05):
        from padl.embedding.text_encoders import make_text_encoder

        self.encoder = encoder or make_text_encoder("minilm")
        self.temperature = temperature
        examples = [(t, e) for t in TASKS for e in TASK_EXAMPLES[t]]
        self._example_emb = self._embed([e for _, e in examples])
        self._example_rows = [[i for i, (t, _) in enumerate(examples) if t == task] for task in TASKS]
        from padl.control.knowledge import THING_COLOURS

        self._things = list(THING_COLOURS)
        self._thing_colour = THING_COLOURS
        self._thing_emb = self._embed(self._things)

    def _embed(self, texts: list[str]) -> torch.Tensor:
        return torch.nn.functional.normalize(self.encoder.encode(texts), dim=-1)

    def _softmax(self, keys: list[str], values: torch.Tensor) -> dict[str, float]:
        p = torch.softmax(values / self.temperature, dim=0)
        return {k: float(v) for k, v in zip(keys, p)}

    @staticmethod
    def task_query(task_command: str) -> str:
        # the verb phrase matters, not which object: "the red block" -> "it"
        return _OBJECT_PHRASE.sub("it", task_command.strip().rstrip(".!"), count=1)

    def texts_to_encode(self, task_command: str) -> list[str]:
        return [self.task_query(task_command)]

    def task_scores(self, task_command: str) -> dict[str, float]:
        sims = (self._embed([self.task_query(task_command)]) @ self._example_emb.T)[0]
        best = torch.stack([sims[rows].max() for rows in self._example_rows])
        return self._softmax(list(TASKS), best)

    def object_scores(self, task_command: str, objects: list[str]) -> dict[str, float]:
        table = colour_table()
        colours = {o: table[o] for o in objects}
        words = re.findall(r"[a-z]+", task_command.lower())
        named = [o for o in objects if o in words]
        if len(named) == 1:
            return {o: float(o == named[0]) for o in objects}
        mention = find_colour(task_command)
        if mention is None:
            thing = self._thing_mention(task_command)
            if thing is not None:
                mention = find_colour(thing)
        if mention is not None:
            scores = ground_colour(mention.rgb, colours)
            total = sum(scores.values())
            return {o: s / total for o, s in scores.items()}
        # nothing colour-like: let the encoder compare the paper's candidate sentences
        context, endings = object_candidates(task_command, objects)
        sims = (self._embed([context]) @ self._embed(endings).T)[0]
        return self._softmax(objects, sims)

    def names_object(self, task_command: str, objects: list[str]) -> bool:
        return super().names_object(task_command, objects) or self._thing_mention(task_command) is not None

    def _thing_mention(self, text: str, threshold: float = 0.6) -> str | None:
        """The colour name of the best-matching lexicon thing among the command's word n-grams."""
        words = re.findall(r"[a-z]+", text.lower())[:_MAX_THING_WORDS]
        grams = [" ".join(words[i:i + n]) for n in (1, 2, 3) for i in range(len(words) - n + 1)]
        if not grams:
            return None
        sims, things = (self._embed(grams) @ self._thing_emb.T).max(dim=1)
        # a longer match wins a near tie ("fire engine" -> fire truck over "fire" -> flame)
        bonus = torch.tensor([0.06 * (len(g.split()) - 1) for g in grams])
        best = int((sims + bonus).argmax())
        if float(sims[best]) < threshold:
            return None
        return self._thing_colour[self._things[int(things[best])]]


# --- the Hugging Face multiple-choice backend ------------------------------------------------
class HFMultipleChoiceBackend(ParserBackend):
    def __init__(self, path: Path):
        from transformers import AutoModelForMultipleChoice, AutoTokenizer

        if not str(path).strip() or not path.is_dir():
            raise PadlError(f"{path}: no such model directory")
        try:
            self.tokenizer = AutoTokenizer.from_pretrained(str(path), local_files_only=True)
            self.model = AutoModelForMultipleChoice.from_pretrained(str(path), local_files_only=True).eval()
        except Exception as exc:  # transformers raises many kinds, with multi-line messages
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise PadlError(f"{path}: not a multiple-choice model ({first})") from None

    def _answer(self, context: str, endings: list[str]) -> torch.Tensor:
        enc = self.tokenizer([context] * len(endings), endings, return_tensors="pt", padding=True, truncation=True)
        with torch.inference_mode():
            logits = self.model(**{k: v.unsqueeze(0) for k, v in enc.items()}).logits[0]
        return torch.softmax(logits.float(), dim=0)

    def task_scores(self, task_command: str) -> dict[str, float]:
        p = self._answer(*task_candidates(task_command))
        return {t: float(v) for t, v in zip(TASKS, p)}

    def object_scores(self, task_command: str, objects: list[str]) -> dict[str, float]:
        p = self._answer(*object_candidates(task_command, objects))
        return {o: float(v) for o, v in zip(objects, p)}


def make_backend(name: str = "minilm", encoder=None) -> ParserBackend:
    """`encoder`: a MiniLM `TextEncoder` to share (e.g. the skill space's), for the minilm backend."""
    if name == "minilm":
        return MiniLMBackend(encoder if encoder is not None and encoder.name == "minilm" else None)
    if name.startswith("hf-mc:"):
        where = name.removeprefix("hf-mc:").strip()
        if not where:
            raise PadlError("hf-mc: needs a model directory, e.g. hf-mc:/models/bert-swag")
        return HFMultipleChoiceBackend(Path(where).expanduser())
    raise PadlError(f"unknown parser backend {name!r} (known: minilm, hf-mc:/path/to/model)")


def plan_clauses(command: str) -> list[str]:
    """The clauses a command's plan runs, in order: `split_plan`'s, or the whole command when
    it has none (e.g. only a sequencing word)."""
    return split_plan(command) or [command]


class CommandParser:
    """Task command (possibly with a skill in it) -> ParsedCommand, cached per command.

    `skills`: the skill check (`padl.control.skills`) for the skill a command names; None: every
    skill is taken as given. A skill alone that no clip is like is not understood (refusal
    `unknown_skill`, its nearest captions the alternatives); a task command whose manner no clip is
    like keeps its task and drops the manner (`skill` None, `skill_reason` says why)."""

    def __init__(self, objects: list[str], backend: ParserBackend | None = None,
                 skills: SkillVocabulary | None = None):
        if not objects:
            raise PadlError("at least one object is needed")
        table = colour_table()
        unknown = [o for o in objects if o not in table]
        if unknown:
            raise PadlError(f"unknown colour {unknown[0]!r} for an object")
        if len(set(objects)) != len(objects):
            raise PadlError("two objects share a colour")
        self.objects = list(objects)
        self.backend = backend or MiniLMBackend()
        self.skills = skills
        self._cache: BoundedDict[str, ParsedCommand] = BoundedDict(MAX_CACHED_COMMANDS)

    def prefetch(self, command: str, encoder, extra: list[str]) -> None:
        """Embed what parsing `command` needs together with `extra` texts in one encoder call,
        when the backend uses that same encoder (about 14 ms instead of 2 x 11 ms for MiniLM)."""
        texts = list(extra)
        if command not in self._cache and getattr(self.backend, "encoder", None) is encoder:
            task_command, skill = split_command(command)
            texts += self.backend.texts_to_encode(task_command)
            if self.skills is not None and self.skills.encoder is encoder:
                texts += self.skills.texts_to_encode(skill or command)
        if texts:
            encoder.encode(texts)

    def parse_plan(self, command: str) -> list[ParsedCommand]:
        """The steps of a compound command (`padl.control.plan`), each clause parsed on its own;
        a clause that names its object by a pronoun takes the previous step's object."""
        check_command(command)
        steps: list[ParsedCommand] = []
        for clause in plan_clauses(command):
            clause = resolve_pronoun(clause, steps[-1].object if steps else None)
            steps.append(self.parse(clause))
        return steps

    def parse(self, command: str) -> ParsedCommand:
        check_command(command)
        if command not in self._cache:
            self._cache[command] = self._check_skill(self._parse(command))
        return self._cache[command]

    def _check_skill(self, parsed: ParsedCommand) -> ParsedCommand:
        if self.skills is None or not parsed.skill or (not parsed.understood and parsed.task != "skill"):
            return parsed
        reading = self.skills.read(parsed.skill)
        parsed.skill_nearest, parsed.skill_understood = list(reading.nearest), reading.understood
        if reading.understood:
            return parsed
        parsed.skill_reason = reading.reason
        if parsed.task == "skill":
            return _not_understood(parsed, "unknown_skill", reading.reason, [n.caption for n in reading.nearest])
        parsed.skill = None  # the task stands; its manner falls back to the current skill command
        return parsed

    def _parse(self, command: str) -> ParsedCommand:
        task_command, skill = split_command(command)
        names = self.backend.names_object(task_command, self.objects)
        # a thing of a colour alone ("write a poem about autumn", "swim across the lake") is no
        # block: without an object word, a colour, an object's name or a pronoun, a skill alone
        words = re.findall(r"[a-z]+", task_command.lower())
        if not (_mentions_object(task_command) or _PRONOUN_OBJECT.search(task_command)
                or any(o in words for o in self.objects)):
            return ParsedCommand(command, "skill", None, command.strip(), {}, {})  # a skill alone
        tasks = self.backend.task_scores(task_command)
        objs = self.backend.object_scores(task_command, self.objects)
        task, obj = max(tasks, key=tasks.get), max(objs, key=objs.get)
        parsed = ParsedCommand(command, task, obj, skill, tasks, objs)
        unsupported = _UNSUPPORTED.search(command)
        if unsupported:
            reason = f"no task covers {unsupported[0].lower()!r}: padl's tasks face a block, go to one, or knock one over"
            return _not_understood(parsed, "unsupported", reason, [])
        if not names:
            ranked = sorted(objs, key=objs.get, reverse=True)
            reason = f"which block? the command names none of {', '.join(self.objects)} (nor a colour or a thing of one)"
            return _not_understood(parsed, "ambiguous", reason, [f"{task} {o}" for o in ranked[:3]])
        if tasks[task] < MIN_TASK_CONFIDENCE:
            ranked = sorted(tasks, key=tasks.get, reverse=True)
            reason = f"unclear task: {ranked[0]} ({tasks[ranked[0]]:.2f}) or {ranked[1]} ({tasks[ranked[1]]:.2f})"
            return _not_understood(parsed, "unclear", reason, [f"{t} {obj}" for t in ranked[:2]])
        return parsed


def _not_understood(parsed: ParsedCommand, refusal: str, reason: str, alternatives: list[str]) -> ParsedCommand:
    parsed.understood, parsed.refusal, parsed.reason, parsed.alternatives = False, refusal, reason, alternatives
    return parsed


def check_command(command: str) -> None:
    if not command.strip():
        raise PadlError("empty command")
    if len(command) > MAX_COMMAND_CHARS:
        raise PadlError(f"command longer than {MAX_COMMAND_CHARS} characters")
    if not re.search(r"[^\W\d_]", command):
        raise PadlError("a command needs words")
