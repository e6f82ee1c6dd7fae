"""Transcript -> what the robot should do: the parsed command, matched against the store's names.

This is the one path from text to action, shared by the CommandInterpreter system, the
`graspdiagram hear` command and the voice benchmark. A pick whose object matches nothing
known (similarity below the threshold) comes back with `ok=False` and the message
"unknown object 'X'; known objects: ...": nothing moves.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from graspdiagram.errors import UnknownObjectError
from graspdiagram.language import semantic
from graspdiagram.language.asr import Transcript
from graspdiagram.language.intent import LEARN, PICK, UNKNOWN, Command, parse_command


@dataclass(frozen=True)
class Interpretation:
    text: str = ""
    intent: str = "unknown"  # "learn" | "pick" | "unknown"
    object: str = ""  # the spoken object phrase
    match: str | None = None  # the stored name a pick refers to
    similarity: float | None = None
    ok: bool = False  # True when the robot can act on it
    message: str = ""  # why not, for the user
    sequence: int = -1  # the AudioClip / Transcript sequence it answers (-1: none yet)

    def as_dict(self) -> dict:
        return asdict(self)


def interpret(text: str, names: Sequence[str], embeddings: np.ndarray, *,
              threshold: float = semantic.DEFAULT_THRESHOLD,
              encoder: semantic.SentenceEncoder | None = None) -> Interpretation:
    command: Command = parse_command(text)
    base = dict(text=text, intent=command.intent, object=command.object)
    if command.intent == UNKNOWN:
        return Interpretation(**base, message=f"not a command: {command.reason}; say e.g. "
                                              "'robot, learn the mug' or 'pick up the mug'")
    if not command.object:
        return Interpretation(**base, message=f"which object? ({command.reason})")
    if command.intent == LEARN:
        return Interpretation(**base, ok=True)
    assert command.intent == PICK
    try:
        found = semantic.match(command.object, names, embeddings, threshold, encoder)
    except UnknownObjectError as err:
        scores = semantic.similarities(command.object, embeddings, encoder) if len(names) else []
        best = float(np.max(scores)) if len(scores) else None
        return Interpretation(**base, similarity=best, message=err.problem)
    return Interpretation(**base, match=found.name, similarity=found.similarity, ok=True)


def interpret_hypotheses(texts: Sequence[str], names: Sequence[str], embeddings: np.ndarray, *,
                         threshold: float = semantic.DEFAULT_THRESHOLD,
                         encoder: semantic.SentenceEncoder | None = None) -> Interpretation:
    """The recognizer's best text, unless it cannot be acted on and a runner-up hypothesis
    (n-best, already limited to near-equal scores by the recognizer) can: "Robot, clamp the
    mug" fails, "Robot, grab the mug" from the same beam succeeds. A runner-up must keep the
    best one's intent when that one was understood, so a pick never turns into a learn."""
    texts = [t for t in texts if t and t.strip()]
    if not texts:
        return Interpretation(message="nothing was heard")
    first = interpret(texts[0], names, embeddings, threshold=threshold, encoder=encoder)
    if first.ok:
        return first
    for text in texts[1:]:
        other = interpret(text, names, embeddings, threshold=threshold, encoder=encoder)
        if other.ok and (first.intent == UNKNOWN or other.intent == first.intent):
            return other
    return first


def interpret_transcript(transcript: Transcript, names: Sequence[str], embeddings: np.ndarray, *,
                         threshold: float = semantic.DEFAULT_THRESHOLD,
                         encoder: semantic.SentenceEncoder | None = None) -> Interpretation:
    """What a recognizer's transcript asks for. A rescored transcript is taken as it is (its
    text was already chosen among command candidates: trying runners-up would turn a refused
    "pick up the laptop" into a pick of something else); an ambiguous one is refused."""
    if transcript.error:
        return Interpretation(text="", message=transcript.error)
    if not transcript.rescored:
        return interpret_hypotheses([transcript.text, *transcript.alternatives], names, embeddings,
                                    threshold=threshold, encoder=encoder)
    result = interpret(transcript.text, names, embeddings, threshold=threshold, encoder=encoder)
    if transcript.ambiguous and result.ok:
        options = " or ".join(f"'{o}'" for o in transcript.ambiguous)
        return Interpretation(text=result.text, intent=result.intent, object=result.object,
                              message=f"not sure which object was said ({options}); nothing done, "
                                      "please say it again")
    return result
