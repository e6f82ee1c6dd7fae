"""Transcript -> what the robot should do: the parsed command, matched against the store's names.

This is the one path from text to action, shared by the CommandInterpreter system, the
`graspdiagram hear` command and the voice benchmark. A pick names a stored object by meaning
(sentence embeddings, cosine >= 0.6) or by sound (its object phrase sounds like a stored name's
pronunciation key: pronounce.py), so that a name learned as "metro gnome" is found when the
recognizer now spells it "metronome". A pick whose object matches nothing known comes back with
`ok=False` and the message "unknown object 'X'; known objects: ...": nothing moves.

Where the robot is unsure, it asks first (ConfirmConfig): the interpretation comes back with
intent "confirm" and the question in `message`:
- a learn of a name in no list, with a close rival, or that sounds like nothing the recognizer
  heard (a listed name the prior brought in): "did you say 'metronome'? (yes / no)";
- a pick of a name that several stored names hold ("marker" beside "red marker" and "blue
  marker"), or of two objects nearly as likely: "which one: the red marker or the blue marker?";
- a pick of a name that comes near a stored one without matching it: "did you mean the teapot?".
The next utterance answers it (interpret_answer): "yes" carries the command out, "no" drops it,
a new command replaces it, and a name said alone answers the question: the name the robot
should learn (asked about in turn: "did you say 'metronome'?"), or the stored object meant.
A learn's readings the person turned down are not asked about again; after
ConfirmConfig.max_turns questions the command is dropped.

A name that extends a stored one is a name of its own: "learn the red marker" beside a stored
"marker" learns "red marker" (rescore.py), and a pick of "marker" then asks which.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, replace
from typing import Sequence

import numpy as np

from graspdiagram.language import semantic
from graspdiagram.language.asr import HEARD, Transcript
from graspdiagram.language.intent import (LEARN, NO, PICK, UNKNOWN, YES, Command, parse_answer, parse_command,
                                          tokenize)
from graspdiagram.language.names import name_key
from graspdiagram.language.object_vocabulary import object_vocabulary
from graspdiagram.language.pronounce import key_similarity, sound_similarity

NAME = "name"  # a transcript that holds a name said alone (rescore.NAME)

CONFIRM = "confirm"  # the robot asks "did you say X?" before acting

# A pick's object phrase that sounds at least this much like a stored name's key names it
# (when no name is nearer in meaning); chosen on the voice bench's development set.
SOUND_MATCH = 0.75
# Two readings of a name this alike are the same reading (one the person turned down is not
# asked about again).
SAME_READING = 0.9


@dataclass(frozen=True)
class ConfirmConfig:
    """When to ask before acting instead of acting or refusing."""

    # Two objects nearly as likely: ask which (the person answers with the name) instead of refusing.
    ambiguous: bool = True
    unlisted_learns: bool = True  # a learn of a name in no list (its spelling is a guess)
    learn_margin: float = 2.0  # a learn whose lead over another name is below this (nats)
    # A learn of a listed or stored name that sounds less than this like what the free beam
    # heard (the prior put it there: "battery" for a heard "material") is asked about; 1.0:
    # every name the beam did not hear word for word (a correction is confirmed first).
    learn_sound: float = 1.0
    # A pick of an unknown name that comes this near a stored one (cosine; sound) is asked
    # about ("did you mean the teapot?") instead of refused.
    near_similarity: float = 0.45
    near_sound: float = 0.55
    known_learns: bool = True  # a learn of a name already stored (teaching it again is rare; a mishearing is not)
    unheard_verbs: bool = True  # no command verb made out, one stored name heard: "did you mean the X?"
    missing_objects: bool = True  # a command without an object: "which object?" / "what is it called?"
    framed: bool = True  # a command the rescoring put in a plain frame (no verb heard) is asked about
    commands_in_answers: bool = True  # a command said where an answer was expected is asked about first
    # A name said again, alone, for a learn: the everyday name that sounds at least this much
    # like every reading heard for it (the question's and the answer's) is asked about first
    # ("decadal", "t-cadle" -> "tea kettle"); 0: off. The vocabulary helps the spelling only.
    vocabulary_sound: float = 0.65
    max_turns: int = 3  # questions about one command before it is dropped


@dataclass(frozen=True)
class Interpretation:
    text: str = ""
    intent: str = "unknown"  # "learn" | "pick" | "unknown" | "confirm"
    object: str = ""  # the spoken object phrase (a learn: the name to store, as heard)
    match: str | None = None  # the stored name a pick refers to
    similarity: float | None = None
    ok: bool = False  # True when the robot can act on it
    message: str = ""  # why not, for the user; for a "confirm", the question
    sequence: int = -1  # the AudioClip / Transcript sequence it answers (-1: none yet)
    confirms: str = ""  # for a "confirm": the intent ("learn" | "pick") a "yes" carries out
    readings: tuple[str, ...] = ()  # a learn: other readings of the name heard (its pronunciation key)
    options: tuple[str, ...] = ()  # a "which one?" question: the stored names it asks between
    rejected: tuple[str, ...] = ()  # a learn's readings the person turned down
    turn: int = 0  # questions asked so far about this command
    sound: float | None = None  # a pick: how alike the phrase sounds to the matched name's key

    def as_dict(self) -> dict:
        return asdict(self)


# ---- picks: by meaning and by sound -------------------------------------------------------------


@dataclass(frozen=True)
class PickMatch:
    name: str | None  # the stored name meant (None: unknown, or ask which)
    similarity: float | None  # cosine of the best name by meaning
    sound: float | None  # sound similarity of the chosen (or nearest) name
    options: tuple[str, ...] = ()  # several stored names fit: ask which
    nearest: str | None = None  # the nearest name when none matches
    message: str = ""


def _words(text: str) -> list[str]:
    return [w for w in re.findall(r"[a-z0-9']+", text.lower()) if w not in ("the", "a", "an")]


def holders(phrase: str, names: Sequence[str]) -> list[str]:
    """The stored names that hold every word of `phrase` in order ("marker": "red marker",
    "blue marker", "marker")."""
    said = _words(phrase)
    out = []
    for name in names:
        words = _words(name)
        if said and any(words[i:i + len(said)] == said for i in range(len(words) - len(said) + 1)):
            out.append(name)
    return out


def resolve_pick(phrase: str, names: Sequence[str], embeddings: np.ndarray, keys: Sequence[str] = (), *,
                 threshold: float = semantic.DEFAULT_THRESHOLD, sound_match: float = SOUND_MATCH,
                 encoder: semantic.SentenceEncoder | None = None) -> PickMatch:
    """The stored name a pick's object phrase means: by name (a phrase several names hold
    asks which), by meaning (cosine >= threshold) and by sound (>= sound_match); where the two
    disagree, which of the two."""
    names = list(names)
    phrase = " ".join(phrase.split())
    if not phrase:
        return PickMatch(None, None, None, message="no object was named")
    if not names:
        return PickMatch(None, None, None, message=f"unknown object '{phrase}'; known objects: none")
    keys = list(keys) + [""] * (len(names) - len(keys))
    same = [n for n in names if name_key(n) == name_key(phrase)]
    held = holders(phrase, names)
    if len(held) > 1:  # "marker" beside "red marker" and "blue marker": which one?
        return PickMatch(None, None, None, options=tuple(held),
                         message=f"which one: {' or '.join('the ' + h for h in held)}?")
    if same:
        return PickMatch(same[0], 1.0, 1.0)
    scores = semantic.similarities(phrase, embeddings, encoder)
    by_meaning = int(np.argmax(scores))
    sounds = [key_similarity(phrase, k, n) for n, k in zip(names, keys)]
    by_sound = int(np.argmax(sounds))
    meaning_ok = scores[by_meaning] >= threshold
    sound_ok = sounds[by_sound] >= sound_match
    cosine = float(scores[by_meaning])
    if meaning_ok and sound_ok and by_meaning != by_sound:
        pair = (names[by_meaning], names[by_sound])
        return PickMatch(None, cosine, float(sounds[by_sound]), options=pair,
                         message=f"which one: the {pair[0]} or the {pair[1]}?")
    if meaning_ok:
        return PickMatch(names[by_meaning], cosine, float(sounds[by_meaning]))
    if sound_ok:
        return PickMatch(names[by_sound], float(scores[by_sound]), float(sounds[by_sound]))
    nearest = by_meaning if scores[by_meaning] - threshold >= sounds[by_sound] - sound_match else by_sound
    known = ", ".join(names)
    return PickMatch(None, cosine, float(sounds[nearest]), nearest=names[nearest],
                     message=f"unknown object '{phrase}'; known objects: {known} (closest: {names[nearest]}, "
                             f"similarity {scores[nearest]:.2f} < {threshold:.2f}, sound {sounds[nearest]:.2f} "
                             f"< {sound_match:.2f})")


# ---- text -> interpretation ---------------------------------------------------------------------


def interpret(text: str, names: Sequence[str], embeddings: np.ndarray, *,
              threshold: float = semantic.DEFAULT_THRESHOLD,
              encoder: semantic.SentenceEncoder | None = None, keys: Sequence[str] = ()) -> Interpretation:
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
    found = resolve_pick(command.object, names, embeddings, keys, threshold=threshold, encoder=encoder)
    if found.name is None:
        return Interpretation(**base, similarity=found.similarity, sound=found.sound, options=found.options,
                              match=None, message=found.message if not found.options else
                              f"not sure which object was meant ({' or '.join(map(repr, found.options))}); "
                              "nothing done, please say it again")
    return Interpretation(**base, match=found.name, similarity=found.similarity, sound=found.sound, ok=True)


def interpret_hypotheses(texts: Sequence[str], names: Sequence[str], embeddings: np.ndarray, *,
                         threshold: float = semantic.DEFAULT_THRESHOLD,
                         encoder: semantic.SentenceEncoder | None = None, keys: Sequence[str] = ()) -> Interpretation:
    """The recognizer's best text, unless it cannot be acted on and a runner-up hypothesis
    (n-best, already limited to near-equal scores by the recognizer) can: "Robot, clamp the
    mug" fails, "Robot, grab the mug" from the same beam succeeds. A runner-up must keep the
    best one's intent when that one was understood, so a pick never turns into a learn."""
    texts = [t for t in texts if t and t.strip()]
    if not texts:
        return Interpretation(message="nothing was heard")
    first = interpret(texts[0], names, embeddings, threshold=threshold, encoder=encoder, keys=keys)
    if first.ok:
        return first
    for text in texts[1:]:
        other = interpret(text, names, embeddings, threshold=threshold, encoder=encoder, keys=keys)
        if other.ok and (first.intent == UNKNOWN or other.intent == first.intent):
            return other
    return first


def interpret_transcript(transcript: Transcript, names: Sequence[str], embeddings: np.ndarray, *,
                         threshold: float = semantic.DEFAULT_THRESHOLD,
                         encoder: semantic.SentenceEncoder | None = None,
                         confirm: ConfirmConfig | None = ConfirmConfig(), keys: Sequence[str] = ()) -> Interpretation:
    """What a recognizer's transcript asks for. A rescored transcript is taken as it is (its
    text was already chosen among command candidates: trying runners-up would turn a refused
    "pick up the laptop" into a pick of something else); where it is unsure, the robot asks
    (`confirm`; None: never ask, refuse instead)."""
    if transcript.error:
        return Interpretation(text="", message=transcript.error)
    if not transcript.rescored:
        return interpret_hypotheses([transcript.text, *transcript.alternatives], names, embeddings,
                                    threshold=threshold, encoder=encoder, keys=keys)
    result = interpret(transcript.text, names, embeddings, threshold=threshold, encoder=encoder, keys=keys)
    if confirm is not None and result.intent == UNKNOWN and confirm.unheard_verbs:
        named = _named_in(transcript, names)
        if named is not None:  # "Robot, please catch the hair brush.": no verb made out, a stored name heard
            return ask(replace(result, intent=PICK, object=named, match=named, ok=True))
    if confirm is not None and confirm.missing_objects and result.intent in (LEARN, PICK) and not result.object:
        return ask_what(result)
    if result.intent == LEARN and result.ok:
        result = replace(result, readings=tuple(r for r in transcript.readings if r != result.object))
    if confirm is not None and confirm.framed and transcript.framed and result.ok and not transcript.ambiguous:
        return ask(result)  # the beam heard no command: "Come here, come here." -> "Give me the mug."?
    if result.intent == PICK and not result.ok:
        if result.options and confirm is not None and confirm.ambiguous:
            return ask_which(result, result.options)
        nearest = _nearest(result, names, embeddings, keys, encoder)
        if confirm is not None and nearest is not None and (
                (result.similarity or 0.0) >= confirm.near_similarity or (result.sound or 0.0) >= confirm.near_sound):
            return ask(replace(result, match=nearest, ok=True))
        return result
    if not result.ok:
        return result
    if transcript.ambiguous:
        if confirm is not None and confirm.ambiguous:
            if result.intent == PICK:
                return ask_which(result, tuple(o for o in transcript.ambiguous if o in names) or transcript.ambiguous)
            return ask(result)
        options = " or ".join(f"'{o}'" for o in transcript.ambiguous)
        return Interpretation(text=result.text, intent=result.intent, object=result.object,
                              message=f"not sure which object was said ({options}); nothing done, "
                                      "please say it again")
    if confirm is not None and result.intent == LEARN and (
            confirm.unlisted_learns and transcript.object_kind == HEARD
            or confirm.known_learns and any(name_key(n) == name_key(result.object) for n in names)
            or transcript.margin is not None and transcript.margin < confirm.learn_margin
            or transcript.sounds_heard is not None and transcript.sounds_heard < confirm.learn_sound):
        return ask(result)
    return result


def _named_in(transcript: Transcript, names: Sequence[str]) -> str | None:
    """The one stored name the recognizer's text holds word for word, when it holds no command
    verb and is no negated command (None: none, or several)."""
    command = parse_command(transcript.text)
    if command.intent != UNKNOWN or command.reason != "no learn or pick verb in the sentence":
        return None
    said = _words(transcript.text)
    found = [n for n in names if _words(n) and any(said[i:i + len(_words(n))] == _words(n)
                                                  for i in range(len(said) - len(_words(n)) + 1))]
    longest = [n for n in found if not any(o != n and len(_words(o)) > len(_words(n)) and n in o for o in found)]
    return longest[0] if len(longest) == 1 else None


def ask_what(result: Interpretation) -> Interpretation:
    """The question for a command without an object: "which object?" / "what is it called?"."""
    question = "which object should I pick up?" if result.intent == PICK else "what is the object called?"
    return replace(result, intent=CONFIRM, confirms=result.intent, ok=False, match=None, options=(),
                   message=question, turn=result.turn + 1)


def _nearest(result: Interpretation, names, embeddings, keys, encoder) -> str | None:
    if not names or not result.object:
        return None
    found = resolve_pick(result.object, names, embeddings, keys, encoder=encoder)
    return found.nearest


def ask(result: Interpretation) -> Interpretation:
    """The question to ask before carrying out `result` (an actionable learn or pick)."""
    if result.intent == PICK:
        question = f"did you mean the {result.match}? (yes / no)"
    else:
        question = f"did you say '{result.object}'? (yes / no)"
    return replace(result, intent=CONFIRM, confirms=result.intent, ok=False, message=question,
                   turn=result.turn + 1)


def ask_which(result: Interpretation, options: Sequence[str]) -> Interpretation:
    """The question "which one: the X or the Y?" before a pick (the answer is a name)."""
    options = tuple(dict.fromkeys(options))
    question = f"which one: {' or '.join('the ' + o for o in options)}?"
    return replace(result, intent=CONFIRM, confirms=PICK, ok=False, match=None, options=options, message=question,
                   turn=result.turn + 1)


# ---- the answer to a question -------------------------------------------------------------------

_ANSWER_LEADS = (("i", "said"), ("i", "say"), ("i", "mean"), ("i", "meant"), ("it", "is"), ("that", "is"),
                 ("the", "name", "is"), ("it", "is", "called"), ("i", "want"), ("no",), ("not",))
_NOT_A_NAME_ALONE = frozenset({"what", "huh", "sorry", "pardon", "ok", "well", "yes", "no", "the", "a", "an",
                               "this", "that", "it", "please", "robot", "and", "so", "oh", "hello", "wrong", "right",
                               "correct", "incorrect", "nope", "yeah", "yep", "not", "is", "thank", "you"})


def name_alone(text: str) -> str:
    """The name in an answer said without a command ("The metronome.", "I said metronome"), or ""."""
    words = [w for w in tokenize(text) if re.match(r"[a-z0-9]", w)]
    changed = True
    while changed and words:
        changed = False
        for lead in _ANSWER_LEADS:
            if tuple(words[: len(lead)]) == lead and len(words) > len(lead):
                words, changed = words[len(lead):], True
    while words and words[0] in ("the", "a", "an", "this", "that", "my"):
        words = words[1:]
    while words and words[-1] in ("please", "robot", "thanks"):
        words = words[:-1]
    if not words or all(w in _NOT_A_NAME_ALONE for w in words) or len(words) > 4:
        return ""
    return " ".join(words)


def _heard_texts(transcript: Transcript) -> list[str]:
    """What the free beam heard (best first), whatever the rescoring made of it."""
    texts = [transcript.heard or transcript.text, *transcript.alternatives]
    return [t for t in dict.fromkeys(texts) if t and t.strip()]


def interpret_answer(question: Interpretation, transcript: Transcript, names: Sequence[str],
                     embeddings: np.ndarray, *, threshold: float = semantic.DEFAULT_THRESHOLD,
                     encoder: semantic.SentenceEncoder | None = None,
                     confirm: ConfirmConfig | None = ConfirmConfig(), keys: Sequence[str] = ()) -> Interpretation:
    """The next utterance after a "confirm": yes carries the question's command out (a "which
    one?" needs a name), no drops it, a new command is interpreted as such, a name said alone
    answers the question; anything else asks again. A learn's new reading is asked about in
    turn (unless the person turned it down already); a pick's name resolves among the
    question's options (or all stored names)."""
    max_turns = confirm.max_turns if confirm is not None else ConfirmConfig().max_turns
    heard = _heard_texts(transcript) if not transcript.error else []
    said = parse_answer(heard[0]) if heard else ""
    if said == YES and not question.options:
        return replace(question, intent=question.confirms, confirms="", ok=True, message="")
    if said == NO and not name_alone(heard[0]):
        return Interpretation(text=transcript.text, message="nothing done; please say the command again")
    command = parse_command(heard[0]) if heard else Command(UNKNOWN, "")
    if command.intent in (LEARN, PICK) and command.object:  # a new command replaces the question ...
        result = interpret_transcript(transcript, names, embeddings, threshold=threshold, encoder=encoder,
                                      confirm=confirm, keys=keys)
        if result.ok and transcript.rescored and confirm is not None and confirm.commands_in_answers:
            return ask(result)  # ... asked about first: an answer misheard as one ("Take a toll.") must not act
        return result
    spoken = [name_alone(t) for t in heard]
    if transcript.rescored and transcript.object and transcript.intent in (NAME, question.confirms):
        spoken.insert(0, transcript.object)  # the rescoring's reading of the name said alone
    spoken = [n for n in dict.fromkeys(spoken) if n]
    if question.turn >= max_turns:
        return Interpretation(text=transcript.text, intent=UNKNOWN, object=question.object,
                              message=f"nothing done: the name was not made out after {question.turn} questions; "
                                      "please say the command again")
    if not spoken:
        again = replace(question, turn=question.turn + 1)
        lead = "please say the name" if question.options else "please answer yes or no, or say the name"
        base = question.message.split(": ", 1)[1] if question.message.startswith("please ") else question.message
        return replace(again, message=f"{lead}: {base}", text=transcript.text)
    if question.confirms == PICK:
        return _answer_pick(question, transcript, spoken, names, embeddings, keys, threshold, encoder)
    return _answer_learn(question, transcript, spoken, confirm.vocabulary_sound if confirm is not None else 0.0)


def _answer_pick(question, transcript, spoken, names, embeddings, keys, threshold, encoder) -> Interpretation:
    pool = list(question.options) if question.options else list(names)
    index = {n: i for i, n in enumerate(names)}
    sub = [i for i in (index.get(n) for n in pool) if i is not None]
    pool_names = [names[i] for i in sub]
    pool_keys = [(list(keys) + [""] * len(names))[i] for i in sub]
    pool_embeddings = np.asarray(embeddings)[sub] if len(sub) else embeddings
    for name in spoken:
        found = resolve_pick(name, pool_names, pool_embeddings, pool_keys, threshold=threshold, encoder=encoder)
        if found.name is not None:
            return replace(question, intent=PICK, confirms="", ok=True, match=found.name, object=name,
                           similarity=found.similarity, sound=found.sound, options=(), message="",
                           text=transcript.text or question.text)
    # not one of the options: the name among all stored objects, asked about if unsure
    best = resolve_pick(spoken[0], names, embeddings, keys, threshold=threshold, encoder=encoder)
    if best.name is not None:
        return replace(question, intent=PICK, confirms="", ok=True, match=best.name, object=spoken[0],
                       similarity=best.similarity, sound=best.sound, options=(), message="",
                       text=transcript.text or question.text)
    if best.options:
        return ask_which(replace(question, intent=PICK), best.options)
    if best.nearest is not None:
        return ask(replace(question, intent=PICK, match=best.nearest, options=()))
    return Interpretation(text=transcript.text, intent=UNKNOWN, object=spoken[0], message=best.message)


def listed_by_sound(readings: Sequence[str], threshold: float) -> str | None:
    """The everyday name (object_vocabulary) that sounds most like all of `readings`, when it
    sounds at least `threshold` like each of them; None otherwise."""
    readings = [r for r in dict.fromkeys(readings) if r]
    if len(readings) < 2 or threshold <= 0:
        return None
    best, best_score = None, threshold
    for name in object_vocabulary():
        score = min(sound_similarity(name, r) for r in readings)
        if score >= best_score:
            best, best_score = name, score
    return best


def _answer_learn(question, transcript, spoken, vocabulary_sound: float = 0.0) -> Interpretation:
    rejected = tuple(dict.fromkeys(question.rejected + (question.object,)))
    listed = listed_by_sound([spoken[0], question.object], vocabulary_sound) if spoken and question.object else None
    if listed is not None and listed not in spoken:
        spoken = [listed] + list(spoken)
    fresh = [n for n in spoken if all(sound_similarity(n, r) < SAME_READING for r in rejected)]
    if not fresh:
        again = replace(question, turn=question.turn + 1, rejected=rejected, text=transcript.text,
                        message=f"I heard '{spoken[0]}' again; please say the name once more, slowly")
        return again
    name = fresh[0]
    readings = tuple(n for n in dict.fromkeys(fresh[1:] + list(transcript.readings)) if n != name)
    return ask(replace(question, intent=LEARN, object=name, readings=readings, rejected=rejected,
                       text=transcript.text, options=()))
