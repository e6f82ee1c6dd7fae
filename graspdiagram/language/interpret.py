"""Transcript -> what the robot should do: the parsed command, matched against the store's names.

This is the one path from text to action, shared by the CommandInterpreter system, the
`graspdiagram hear` command and the voice benchmark. A pick whose object matches nothing
known (similarity below the threshold) comes back with `ok=False` and the message
"unknown object 'X'; known objects: ...": nothing moves.

Where the recognizer is unsure of the object (a learn of a name in no list or with a close
rival; optionally two stored objects nearly as likely: ConfirmConfig), the robot asks first:
the interpretation comes back with intent "confirm" ("did you say 'metronome'? (yes / no)"),
and the next utterance answers it (interpret_answer): "yes" carries the command out, "no"
drops it, a new command replaces it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Sequence

import numpy as np

from graspdiagram.errors import UnknownObjectError
from graspdiagram.language import semantic
from graspdiagram.language.asr import HEARD, Transcript
from graspdiagram.language.intent import LEARN, NO, PICK, UNKNOWN, YES, Command, parse_answer, parse_command

CONFIRM = "confirm"  # the robot asks "did you say X?" before acting


@dataclass(frozen=True)
class ConfirmConfig:
    """When to ask before acting instead of acting or refusing."""

    # Two objects nearly as likely: ask about the likelier instead of refusing (off: on the
    # dev set the likelier one was not the one said).
    ambiguous: bool = False
    unlisted_learns: bool = True  # a learn of a name in no list (its spelling is a guess)
    learn_margin: float = 2.0  # a learn whose lead over another name is below this (nats)


@dataclass(frozen=True)
class Interpretation:
    text: str = ""
    intent: str = "unknown"  # "learn" | "pick" | "unknown"
    object: str = ""  # the spoken object phrase
    match: str | None = None  # the stored name a pick refers to
    similarity: float | None = None
    ok: bool = False  # True when the robot can act on it
    message: str = ""  # why not, for the user; for a "confirm", the question
    sequence: int = -1  # the AudioClip / Transcript sequence it answers (-1: none yet)
    confirms: str = ""  # for a "confirm": the intent ("learn" | "pick") a "yes" carries out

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
                         encoder: semantic.SentenceEncoder | None = None,
                         confirm: ConfirmConfig | None = ConfirmConfig()) -> Interpretation:
    """What a recognizer's transcript asks for. A rescored transcript is taken as it is (its
    text was already chosen among command candidates: trying runners-up would turn a refused
    "pick up the laptop" into a pick of something else); an ambiguous one is refused, or asked
    about (`confirm`, None: never ask)."""
    if transcript.error:
        return Interpretation(text="", message=transcript.error)
    if not transcript.rescored:
        return interpret_hypotheses([transcript.text, *transcript.alternatives], names, embeddings,
                                    threshold=threshold, encoder=encoder)
    result = interpret(transcript.text, names, embeddings, threshold=threshold, encoder=encoder)
    if not result.ok:
        return result
    if transcript.ambiguous:
        if confirm is not None and confirm.ambiguous:
            return ask(result)
        options = " or ".join(f"'{o}'" for o in transcript.ambiguous)
        return Interpretation(text=result.text, intent=result.intent, object=result.object,
                              message=f"not sure which object was said ({options}); nothing done, "
                                      "please say it again")
    if confirm is not None and result.intent == LEARN and (
            confirm.unlisted_learns and transcript.object_kind == HEARD
            or transcript.margin is not None and transcript.margin < confirm.learn_margin):
        return ask(result)
    return result


def ask(result: Interpretation) -> Interpretation:
    """The question to ask before carrying out `result` (an actionable learn or pick)."""
    if result.intent == PICK:
        question = f"did you mean the {result.match}? (yes / no)"
    else:
        question = f"did you say '{result.object}'? (yes / no)"
    return replace(result, intent=CONFIRM, confirms=result.intent, ok=False, message=question)


def interpret_answer(question: Interpretation, transcript: Transcript, names: Sequence[str],
                     embeddings: np.ndarray, *, threshold: float = semantic.DEFAULT_THRESHOLD,
                     encoder: semantic.SentenceEncoder | None = None,
                     confirm: ConfirmConfig | None = ConfirmConfig()) -> Interpretation:
    """The next utterance after a "confirm": yes carries the question's command out, no drops
    it; a new command is interpreted as such; anything else asks again."""
    said = parse_answer(transcript.text) if not transcript.error else ""
    if said == YES:
        return replace(question, intent=question.confirms, confirms="", ok=True, message="")
    if said == NO:
        return Interpretation(text=transcript.text, message="nothing done; please say the command again")
    result = interpret_transcript(transcript, names, embeddings, threshold=threshold, encoder=encoder,
                                  confirm=confirm)
    if result.intent != UNKNOWN:
        return result
    again = ask(replace(question, intent=question.confirms))
    return replace(again, message=f"please answer yes or no: {again.message}")
