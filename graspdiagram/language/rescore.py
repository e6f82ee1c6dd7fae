"""Command rescoring: the recognizer's n-best turned into command candidates, scored by Whisper.

Whisper tiny hears "bring me the glue stick" as "bring meat and a new stick" when it has to
guess freely, yet the right sentence is often nearly as likely to it once it is *asked*. So:

1. the free beam search (asr.WhisperRecognizer.decode) gives a few hypotheses;
2. each one that parses as a command has its object phrase replaced by candidate names:
   for a pick, the names in the store (a closed set); for a learn, names from a prior
   vocabulary of everyday objects (object_vocabulary.py) shortlisted by how the heard phrase
   is spelt and by how likely Whisper finds their first token there; each also with "the"
   before it;
3. every candidate and every original hypothesis is scored by Whisper's decoder on the same
   audio (log P(text | audio), teacher forced, whisper_decoder.py), plus a log-prior bonus
   for a stored name in a pick and for a vocabulary name in a learn (in full only where the
   name is spelt like a heard phrase: a name only the acoustic shortlist brought in, "keys"
   where the beam said "kazoo", gets less, RescoreConfig.prior);
   when no hypothesis holds a command at all ("A bit of a tape measure up."), the plain
   command frames (COMMAND_FRAMES: "pick up the _", "learn the _", ...) take their place,
   after the hypothesis's wake word if it has one, so a command that the beam lost
   entirely can still be found; a sentence that is no command stays far less likely as one;
4. the best one wins; a free-form hypothesis wins when the audio says it more clearly than
   any known or listed name ("pick up the laptop" stays unknown; a learn of "ukulele" stays
   "ukulele"). When the best and the best candidate for *another* object are closer than
   `ambiguity_margin`, the transcript is marked ambiguous and the interpreter refuses:
   an "unknown, say again" is better than picking the wrong object. The transcript also
   says where the chosen object comes from and its lead over the best rival, so that the
   interpreter can ask before a learn it is unsure of (interpret.ConfirmConfig).
5. All this runs first on a 10 s encoder window (fast); only where it gives no sure command
   (is_sure: a command on a stored or listed name without a close rival) is the clip heard
   again in Whisper's native 30 s window.

The bonuses, the spelling ramp and the margin were chosen on the voice benchmark's development set (`graspdiagram
bench voice --set dev`: other voices, names and phrasings than the reported set).
The bonuses are large (4 and 6 nats) because tiny.en, once it has misheard an espeak voice,
finds the right sentence far less likely than its own mishearing; the pick bonus stops short of forcing an unknown name
onto a stored one.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, replace
from difflib import SequenceMatcher
from typing import Sequence

import numpy as np

from graspdiagram.language.asr import (HEARD, KNOWN, LISTED, Decoding, Transcript, WhisperConfig,
                                      WhisperRecognizer)
from graspdiagram.language.audio import AudioClip
from graspdiagram.language.denoise import DenoiseConfig
from graspdiagram.language.intent import DATIVE_VERBS, LEARN, PICK, TRAILER_WORDS, parse_command
from graspdiagram.language.object_vocabulary import object_vocabulary
from graspdiagram.language.pronounce import phoneme_similarity, phonemes
from graspdiagram.language.whisper_decoder import WhisperTextDecoder


@dataclass(frozen=True)
class RescoreConfig:
    known_bonus: float = 4.0  # log-prior (nats) of a stored name, in a pick, over a free phrase
    listed_bonus: float = 6.0  # of a vocabulary name, in a learn, over a free phrase
    ambiguity_margin: float = 1.0  # best vs another object closer than this: refuse
    max_hypotheses: int = 3  # n-best hypotheses that candidates are made from
    shortlist: int = 8  # vocabulary names per hypothesis, by spelling and by acoustics each
    max_known: int = 40  # store names per hypothesis (shortlisted the same way beyond this)
    command_frames: bool = True  # the fallback of step 2 for hypotheses without a command
    # Score with the beam's own context (command prompt + store names) rather than none: the
    # context is part of what the recognizer believes.
    score_with_prompt: bool = True
    # Stop scoring a candidate once it cannot win or come within the margin (exact; off only
    # to check that).
    prune: bool = True
    # Encoder window of a first, faster pass (asr.WhisperConfig.window_s); a transcript that
    # is not sure (is_sure) is heard again in the full window. None: one pass, full window.
    first_window_s: float | None = 10.0
    # A vocabulary name gets its full bonus only where it sounds like something heard (a
    # correction: "hand rush" -> "hair brush"); one that only the acoustic shortlist brought
    # in ("keys" where the beam said "kazoo", "battery" where it said "material") gets less,
    # down to none at or below `listed_zero_similarity`. Both 0: the full bonus always.
    # `listed_similarity`: "sound" (pronounce.phoneme_similarity of the phonemes) or
    # "spelling" (spelling_similarity, the rule until 2026-12-18 with a ramp of 0.3-0.6).
    listed_similarity: str = "sound"
    listed_zero_similarity: float = 0.55
    listed_full_similarity: float = 0.8
    sound_shortlist: int = 8  # vocabulary names per learn slot by how alike they sound to the heard phrase
    # Readings of the chosen object kept for its pronunciation key: candidates of the same
    # intent within this many nats of the best (and the n-best's own object phrases).
    reading_margin: float = 3.0

    def prior(self, kind: str, similarity: float = 1.0) -> float:
        """The log-prior of a candidate's object by where it comes from and, for a vocabulary
        name, how alike it is spelt to the nearest heard object phrase."""
        if kind == KNOWN:
            return self.known_bonus
        if kind != LISTED:
            return 0.0
        lo, hi = self.listed_zero_similarity, self.listed_full_similarity
        if similarity >= hi:
            return self.listed_bonus
        if hi <= lo:
            return 0.0
        return self.listed_bonus * max(0.0, (similarity - lo) / (hi - lo))


@dataclass(frozen=True)
class Candidate:
    text: str
    intent: str
    object: str
    kind: str  # HEARD, KNOWN or LISTED
    score: float = 0.0  # log P(text | audio)
    prior: float = 0.0  # RescoreConfig.prior of its object
    framed: bool = False  # made from a plain command frame: the beam heard no command there

    def total(self) -> float:
        return self.score + self.prior


# ---- candidates --------------------------------------------------------------------------------


def phrase_span(text: str, phrase: str) -> tuple[int, int] | None:
    """Character span of the (parsed, lower-case) object phrase in the recognizer's text."""
    words = phrase.split()
    if not words:
        return None
    pattern = r"(?<![\w'])" + r"[\s,\-]+".join(re.escape(w) for w in words) + r"(?![\w'])"
    found = list(re.finditer(pattern, text, flags=re.IGNORECASE))
    return (found[-1].start(), found[-1].end()) if found else None


def _letters(name: str) -> str:
    return "".join(ch for ch in name.lower() if ch.isalpha())


def spelling_similarity(a: str, b: str) -> float:
    """How alike two names are spelt: letters, and their consonant skeletons."""
    la, lb = _letters(a), _letters(b)
    ca, cb = re.sub("[aeiouy]", "", la), re.sub("[aeiouy]", "", lb)
    return max(SequenceMatcher(None, la, lb).ratio(), 0.9 * SequenceMatcher(None, ca, cb).ratio())


@dataclass(frozen=True)
class _Slot:
    prefix: str  # text before the object, as the candidate will say it
    suffix: str  # text after it
    intent: str
    heard: str  # the object phrase that was heard


def command_slots(text: str) -> list[_Slot]:
    """Where a hypothesis names its object: the text around the phrase, as heard and with
    "the" before it ("Please remember, not hand phone." -> "Please remember the _."); and
    right after the verb in the plain command frame, in case the words between were misheard
    ("Bring meat in the red mug." -> "Bring me the _.", "Bring the _.")."""
    command = parse_command(text)
    if command.intent not in (PICK, LEARN) or not command.object:
        return []
    span = phrase_span(text, command.object)
    if span is None or not text[: span[0]].strip():
        return []
    before, after = text[: span[0]].rstrip(), text[span[1]:]
    slots = [_Slot(before, after, command.intent, command.object)]
    # ... and with "the" in place of a heard determiner ("pick my _ up") or added
    if re.search(r"\bthe$", before, flags=re.IGNORECASE):
        with_the = before
    elif re.search(r"\b(a|an|my|your|his|her|our|their|this|that|some)$", before, flags=re.IGNORECASE):
        with_the = re.sub(r"\w+$", "the", before)
    else:
        with_the = re.sub(r"[\s,:;\-]+$", "", before) + " the"
    if with_the != before:
        slots.append(_Slot(with_the, after, command.intent, command.object))
    # "pick" heard without its particle: the particle may have been lost after the object
    # ("Pick message or not." for "pick the scissors up").
    if command.verb_words == ("pick",) and not re.match(r"\s*up\b", after, flags=re.IGNORECASE):
        slots.append(_Slot(with_the, " up" + re.search(r"[.?!]*\s*$", after).group().strip(), command.intent,
                           command.object))
    verb = phrase_span(text[: span[0]], " ".join(command.verb_words))
    # Only where more was heard than the frame holds: words between the verb and the object
    # beyond "me the", or words after the object ("... meat in the red mug.").
    between = re.findall(r"[a-z']+", text[verb[1]: span[0]].lower()) if verb is not None else []
    extra = set(between) - {"me", "the", "a", "an", "up", "us"} or set(re.findall(r"[a-z']+", after.lower())) - TRAILER_WORDS
    if verb is not None and extra:
        said = text[: verb[1]]
        end = re.search(r"[.?!]*\s*$", text).group().strip()
        frames = [" the"] + ([" me the"] if command.intent == PICK and command.verb_words[0] in DATIVE_VERBS else [])
        slots += [_Slot(said + frame, end, command.intent, command.object) for frame in frames]
    unique = {(slot.prefix, slot.suffix): slot for slot in slots}
    return list(unique.values())


def heard_phrases(hypotheses: Sequence[str], slots: Sequence[_Slot]) -> list[str]:
    """What the beam heard where an object is named: the hypotheses' object phrases, and the
    slots' (for command frames: the words after the wake word)."""
    phrases = [parse_command(h).object for h in hypotheses] + [slot.heard for slot in slots]
    return [p for p in dict.fromkeys(phrases) if p]


# A name said alone (the answer to "did you say X?" / "which one?"): candidates of their own,
# the heard words put in no command frame; a transcript may come back with this intent.
NAME = "name"

# The plain frames of a command: (text before the object, text after it, intent).
COMMAND_FRAMES = (
    ("pick up the", ".", PICK), ("pick the", " up.", PICK), ("grab the", ".", PICK),
    ("take the", ".", PICK), ("get the", ".", PICK), ("bring me the", ".", PICK),
    ("hand me the", ".", PICK), ("give me the", ".", PICK),
    ("learn the", ".", LEARN), ("learn", ".", LEARN), ("this is a", ".", LEARN),
    ("remember the", ".", LEARN),
)
_WAKE_WORDS = {"robot", "please", "hey", "ok", "okay", "now", "so"}


def frame_slots(text: str) -> list[_Slot]:
    """COMMAND_FRAMES as slots, after the hypothesis's leading wake words ("Robot, rampless
    crew driver." -> "Robot, pick up the _.", ...); "heard" is the rest of the hypothesis."""
    head, sep, rest = text.partition(",")
    words = re.findall(r"[a-z']+", head.lower())
    if sep and words and all(w in _WAKE_WORDS for w in words):
        lead, heard = head.strip() + ", ", rest.strip()
    else:
        lead, heard = "", text.strip()
    slots = []
    for before, after, intent in COMMAND_FRAMES:
        prefix = lead + before if lead else before[0].upper() + before[1:]
        slots.append(_Slot(prefix, after, intent, re.sub(r"[^\w\s'-]", "", heard).lower()))
    if not lead:  # the words alone, as a name (an answer): "T-cadle." -> "Tea kettle."
        slots.append(_Slot("", ".", NAME, bare_words(text)))
    return slots


def bare_words(text: str) -> str:
    """The words of a hypothesis as a name: lower case, without punctuation or a leading article."""
    words = re.sub(r"[^\w\s'-]", " ", text).lower().split()
    while words and words[0] in ("the", "a", "an", "um", "uh"):
        words = words[1:]
    return " ".join(words)


# ---- the recognizer ----------------------------------------------------------------------------


class CommandRecognizer:
    """A Recognizer: Whisper's n-best, rescored as commands against the store's names (the
    hotwords) and the object vocabulary. Transcripts come back with `rescored=True`."""

    def __init__(self, whisper: WhisperRecognizer | None = None, config: RescoreConfig = RescoreConfig(),
                 vocabulary: Sequence[str] | None = None, bf16: bool | None = None):
        self.whisper = whisper or WhisperRecognizer()
        self.config = config
        self.vocabulary = tuple(vocabulary) if vocabulary is not None else object_vocabulary()
        self._vocabulary_set = frozenset(self.vocabulary)
        self.name = f"{self.whisper.name}+rescore"
        self._bf16 = bf16
        self._decoder = None
        self._tokenizer = None

    def load(self):
        self.whisper.load()
        if self._decoder is None:
            self._decoder = WhisperTextDecoder(self.whisper.model_dir, threads=self.whisper.config.cpu_threads,
                                               bf16=self._bf16)
            self._tokenizer = self.whisper.tokenizer()
        return self

    def transcribe(self, clip: AudioClip, hotwords: Sequence[str] = ()) -> Transcript:
        """Heard first in the short window; heard again in Whisper's full one unless sure."""
        start = time.perf_counter()
        full, first = self.whisper.config.window_s, self.config.first_window_s
        for window in ([first, full] if first is not None and first < full else [full]):
            decoding = self.whisper.decode(clip, hotwords, window_s=window)
            candidates = self.score_candidates(decoding, hotwords)
            transcript = self.choose(decoding, candidates)
            if self.is_sure(transcript, candidates):
                break
        return replace(transcript, seconds=time.perf_counter() - start, window_s=decoding.window_s)

    @staticmethod
    def is_sure(transcript: Transcript, candidates: Sequence[Candidate]) -> bool:
        """A command that names a stored object or, for a learn, an everyday one, with no
        close rival: what the robot would act on. Anything else (no command, an unknown
        name, an ambiguity) the robot would refuse, so it is worth hearing once more."""
        if transcript.ambiguous:
            return False
        chosen = next((c for c in candidates if c.text == transcript.text), None)
        return (chosen is not None and bool(chosen.object) and chosen.kind in (KNOWN, LISTED)
                and chosen.intent in (PICK, LEARN, NAME))

    def score_candidates(self, decoding: Decoding, known: Sequence[str]) -> list[Candidate]:
        """The candidates of the decoding that could be chosen, scored (log P(text | audio))."""
        self.load()
        tok, dec = self._tokenizer, self._decoder
        encode = lambda text: tok.encode(" " + text.strip())  # noqa: E731 (Whisper's words start with a space)
        known = [" ".join(n.lower().split()) for n in known if n and n.strip()]
        hypotheses = list(dict.fromkeys(decoding.texts))[: self.config.max_hypotheses]
        if not hypotheses:
            return []
        if self.config.score_with_prompt:
            prompt = self.whisper.prompt_tokens(tok, self.whisper.config.initial_prompt, known)
        else:
            prompt = tok.sot_sequence + [tok.no_timestamps]
        state = dec.prepare(np.asarray(decoding.encoder_output), prompt)
        out: dict[str, Candidate] = {}
        heard_scores = dec.score(state, [encode(h) + [tok.eot] for h in hypotheses])
        for text, score in zip(hypotheses, heard_scores):
            command = parse_command(text)
            kind = self.kind_of(command, known)
            out[text] = Candidate(text, command.intent, command.object, kind, float(score), self.config.prior(kind))
        slots = [slot for h in hypotheses for slot in command_slots(h)]
        framed = not slots
        if not slots and self.config.command_frames:  # the best hypothesis's words only
            slots = frame_slots(hypotheses[0])
        heard_objects = heard_phrases(hypotheses, slots)
        unique: dict[tuple, _Slot] = {}
        for slot in slots:  # a pick's names do not depend on what was heard (all stored names, when few)
            heard = slot.heard if slot.intent == LEARN or len(known) > self.config.max_known else ""
            unique.setdefault((slot.prefix, slot.suffix, heard), slot)
        slots = list(unique.values())
        slot_states = dec.extend_many(state, [encode(slot.prefix) if slot.prefix else [] for slot in slots])
        for slot, slot_state in zip(slots, slot_states):
            names = self._names_for(slot, known, slot_state, encode)
            if slot.prefix:
                texts = [f"{slot.prefix} {name}{slot.suffix}" for name, _ in names]
            else:  # a name alone: capitalised as a sentence
                texts = [f"{name[:1].upper()}{name[1:]}{slot.suffix}" for name, _ in names]
            fresh = [(t, n, k, encode(n + slot.suffix if slot.prefix else t) + [tok.eot],
                      0.0 if slot.intent == NAME and k == KNOWN else
                      self.prior_of(n, k, [slot.heard] if slot.intent == NAME else heard_objects))
                     for t, (n, k) in zip(texts, names) if t not in out]
            # A candidate's score only falls with each token, so one whose first token already
            # leaves it a margin below the best so far can neither win nor be a close rival
            # (choose): it is not scored further. The chosen command stays the same, and most of
            # a pick's names stop here.
            if self.config.prune:
                floor = max(c.total() for c in out.values()) - self.config.ambiguity_margin
                fresh = [f for f in fresh if slot_state.prefix_score + float(slot_state.last_logprobs[f[3][0]])
                         + f[4] > floor]
            if not fresh:
                continue
            scores = dec.score(slot_state, [tokens for _, _, _, tokens, _ in fresh])
            for (text, name, kind, _, prior), score in zip(fresh, scores):
                out[text] = Candidate(text, slot.intent, name, kind, slot_state.prefix_score + float(score), prior,
                                      framed=framed and slot.intent != NAME)
        return sorted(out.values(), key=lambda c: -c.score)

    def prior_of(self, name: str, kind: str, heard: Sequence[str]) -> float:
        """RescoreConfig.prior of a name put into a slot, by how alike it sounds (or is spelt,
        RescoreConfig.listed_similarity) to the nearest heard phrase."""
        if kind != LISTED:
            return self.config.prior(kind)
        return self.config.prior(kind, self.similarity(name, heard))

    def similarity(self, name: str, heard: Sequence[str]) -> float:
        if self.config.listed_similarity == "spelling":
            return max((spelling_similarity(name, h) for h in heard), default=0.0)
        return max((sound_alike(name, h) for h in heard), default=0.0)

    def kind_of(self, command, known: list[str]) -> str:
        """Where a heard hypothesis's object stands, as for a candidate made from it: a heard
        "glue stick" is as listed as a "lipstick" put in its place, so it gets the same prior."""
        if command.object in known and command.intent in (PICK, LEARN):
            return KNOWN
        if command.intent == LEARN and command.object in self._vocabulary_set:
            return LISTED
        return HEARD

    def _names_for(self, slot: _Slot, known: list[str], state, encode) -> list[tuple[str, str]]:
        """(name, kind) to put in the slot: the store's names for a pick; for a learn, a
        shortlist of the vocabulary and the store (a known object may be taught again)."""
        k = self.config.shortlist
        if slot.intent == NAME and not slot.heard:
            return []
        if slot.intent == PICK:
            pool = [(n, KNOWN) for n in known]
            if len(pool) <= self.config.max_known:
                return pool
            k = self.config.max_known // 2
        else:
            pool = [(n, LISTED) for n in self.vocabulary if n not in known] + [(n, KNOWN) for n in known]
        if not pool:
            return []
        spelling = np.array([spelling_similarity(slot.heard, n) for n, _ in pool])
        first = np.array([float(state.last_logprobs[encode(n)[0]]) for n, _ in pool])
        chosen = set(np.argsort(-spelling)[:k]) | set(np.argsort(-first)[:k])
        if slot.intent in (LEARN, NAME) and self.config.sound_shortlist:
            sound = np.array([sound_alike(slot.heard, n) for n, _ in pool])
            chosen |= set(np.argsort(-sound)[: self.config.sound_shortlist])
        return [pool[i] for i in sorted(chosen)]

    def choose(self, decoding: Decoding, candidates: Sequence[Candidate]) -> Transcript:
        """The best candidate (score + prior bonus) as a transcript; ambiguous if another
        object comes within the margin. A learn of a longer name that holds the best one
        ("red marker" beside "marker") is another name, not a rival: the audio alone (score
        without the prior) decides between the two."""
        base = Transcript(text=decoding.texts[0] if decoding.texts else "", no_speech_prob=decoding.no_speech_prob,
                          avg_logprob=decoding.scores[0] if decoding.scores else 0.0,
                          alternatives=tuple(decoding.texts[1:]), heard=decoding.texts[0] if decoding.texts else "")
        actionable = [c for c in candidates if c.intent in (PICK, LEARN, NAME) and c.object]
        if not actionable:
            return base
        ranked = sorted(candidates, key=lambda c: -c.total())
        best = ranked[0]
        if best.intent not in (PICK, LEARN, NAME) or not best.object:
            return replace(base, text=best.text, rescored=True, alternatives=())
        if best.intent in (LEARN, NAME):
            longer = [c for c in ranked if c.intent == best.intent and c.object and extends(c.object, best.object)
                      and c.score > best.score]
            if longer:
                best = max(longer, key=lambda c: c.score)
        # A rival is another action: a pick of another stored name, a learn of another name.
        same = lambda c: c.intent == best.intent and _letters(c.object) == _letters(best.object)  # noqa: E731
        nested = lambda c: c.intent == best.intent and best.intent in (LEARN, NAME) and (  # noqa: E731
            extends(c.object, best.object) or extends(best.object, c.object))
        rivals = [c for c in ranked if c is not best and c.object and not same(c) and not nested(c)
                  and (c.intent == LEARN and best.intent != NAME or c.intent == NAME and best.intent == NAME
                       or c.intent == PICK and c.kind == KNOWN and best.intent != NAME)]
        ambiguous = ()
        margin = best.total() - rivals[0].total() if rivals else None
        if margin is not None and margin < self.config.ambiguity_margin:
            ambiguous = (best.object, rivals[0].object)
        heard = [parse_command(t).object if best.intent != NAME else bare_words(t)
                 for t in decoding.texts[: self.config.max_hypotheses]]
        heard = [h for h in heard if h]
        close = [c.object for c in ranked if c.intent == best.intent and c.object
                 and best.total() - c.total() <= self.config.reading_margin]
        readings = tuple(r for r in dict.fromkeys(heard + close) if _letters(r) != _letters(best.object))
        # heard word for word: what the beam's best hypothesis says there (a runner-up's reading
        # put in its place is a correction, asked about like any other)
        literal = best.kind == HEARD and not best.framed or bool(heard) and _letters(heard[0]) == _letters(best.object)
        sounds = 1.0 if literal else min(0.999, max((sound_alike(best.object, h) for h in heard), default=0.0))
        return replace(base, text=best.text, rescored=True, ambiguous=ambiguous, alternatives=(),
                       object_kind=best.kind, margin=margin, intent=best.intent, object=best.object,
                       readings=readings[:6], sounds_heard=round(sounds, 3), framed=best.framed)


def extends(longer: str, shorter: str) -> bool:
    """Whether name `longer` holds every word of `shorter` in order and more ("red marker",
    "marker"): a name of its own, not a mishearing of the shorter one."""
    a, b = longer.lower().split(), shorter.lower().split()
    return len(a) > len(b) > 0 and any(a[i:i + len(b)] == b for i in range(len(a) - len(b) + 1))


def sound_alike(a: str, b: str) -> float:
    """How alike two phrases sound (pronounce.phoneme_similarity of their phonemes)."""
    return phoneme_similarity(phonemes(a), phonemes(b))


def make_recognizer(model_dir: str | None = None, window_s: float = 30.0, first_window_s: float | None = 10.0,
                    encoder: str = "auto", denoise: bool = True, rescore: bool = True, *,
                    names_in_prompt: bool = False, vad: bool = False, beam_size: int = 5,
                    listed_similarity: str = "sound"):
    """The recognizer `hear` and `bench voice` run: Whisper (`model_dir`: None / "tiny.en",
    "base", or a folder), rescored as commands unless `rescore` is False (then Whisper's free
    transcript, one pass in `window_s`)."""
    whisper = WhisperRecognizer(WhisperConfig(model_dir=model_dir, window_s=window_s, encoder=encoder,
                                              denoise=DenoiseConfig(enabled=denoise), names_in_prompt=names_in_prompt,
                                              vad=vad, beam_size=beam_size))
    if not rescore:
        return whisper
    return CommandRecognizer(whisper, RescoreConfig(first_window_s=first_window_s, listed_similarity=listed_similarity))
