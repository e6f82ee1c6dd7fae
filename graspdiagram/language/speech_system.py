"""Drake systems of the voice front end: audio clip -> transcript -> command.

    audio (AudioClip) ─► SpeechRecognizer ─► transcript (Transcript) ─► CommandInterpreter ─► command (Interpretation)
                              ▲ hotwords (list[str]) ◄──────────────────────── known_names ┘

Recognition is heavy: the SpeechRecognizer hands each new clip (a new sequence number) to its
worker thread (graspdiagram/offload.py) and outputs the transcript once it is visible (at the
clip's end plus the modelled latency in a simulation, when ready on hardware), so the diagram
never waits for Whisper. The interpreter's sentence-embedding match takes milliseconds and runs
in its own update. Output ports only copy state (no direct feedthrough, so the hotwords loop
above is legal). A clip that holds no speech becomes a transcript with an `error`, and then a
command with intent "unknown": the diagram never throws on bad audio.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Callable, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from graspdiagram.errors import GraspDiagramError
from graspdiagram.language import semantic
from graspdiagram.language.asr import Recognizer, Transcript
from graspdiagram.language.audio import AudioClip, check_speech
from graspdiagram.offload import OffloadConfig, OffloadedSystem, WorkRequest
from graspdiagram.language.intent import LEARN
from graspdiagram.language.interpret import (CONFIRM, ConfirmConfig, Interpretation, interpret_answer,
                                             interpret_transcript)
from graspdiagram.language.pronounce import make_key

LOG = logging.getLogger("graspdiagram.speech")
NamesSource = Callable[[], tuple[list[str], np.ndarray]]
PronunciationsSource = Callable[[], dict[str, str]]


SPEECH_LATENCY_S = 0.6  # modelled: Whisper tiny.en on a 2 s clip, 2 cores (docs/results voice bench)


class SpeechRecognizer(OffloadedSystem):
    """Input `audio` (AudioClip), optional input `hotwords` (list[str]); outputs `transcript`
    (the last clip's, once visible) and `result` (its WorkResult: sequence, times, status)."""

    def __init__(self, recognizer: Recognizer, period_s: float = 0.05,
                 offload: OffloadConfig = OffloadConfig(latency_s=SPEECH_LATENCY_S)):
        super().__init__("speech", period_s, offload)
        self._recognizer = recognizer
        self._audio = self.DeclareAbstractInputPort("audio", AbstractValue.Make(AudioClip()))
        self._hotwords = self.DeclareAbstractInputPort("hotwords", AbstractValue.Make(list()))
        self.DeclareAbstractOutputPort(
            "transcript", lambda: AbstractValue.Make(Transcript()),
            lambda context, out: out.set_value(self.transcript(context)),
            prerequisites_of_calc={self.all_state_ticket()})

    def transcript(self, context) -> Transcript:
        result = self.result(context)
        return result.value if result.value is not None else Transcript()

    def request(self, context, state) -> WorkRequest | None:
        clip: AudioClip = self._audio.Eval(context)
        if len(clip.samples) == 0 or clip.sequence == state.requested:
            return None
        hotwords: Sequence[str] = self._hotwords.Eval(context) if self._hotwords.HasValue(context) else []
        return WorkRequest(clip.sequence, context.get_time(), (clip, tuple(hotwords)))

    def work(self, request: WorkRequest) -> Transcript:
        clip, hotwords = request.inputs
        try:
            check_speech(np.asarray(clip.samples), clip.rate, clip.source or "audio clip")
            transcript = self._recognizer.transcribe(clip, hotwords=list(hotwords))
        except GraspDiagramError as err:
            transcript = Transcript(text="", no_speech_prob=1.0, error=err.problem)
        return replace(transcript, sequence=clip.sequence)


class CommandInterpreter(LeafSystem):
    """Input `transcript`; outputs `command` (Interpretation) and `known_names` (list[str]).

    `names_source` returns (names, embeddings) of the known objects, e.g. the bound method
    ObjectStore.name_embeddings; it is read again for every new transcript, so an object
    learned meanwhile is known at once. While the command held is a "confirm" (the robot asked
    "did you say X?"), the next transcript is taken as its answer (interpret.interpret_answer).

    Pronunciation keys (pronounce.py): `pronunciations` returns name -> key of the known
    objects and `record_pronunciation(name, key)` stores one (ObjectStore.pronunciations and
    .set_pronunciation; both default to those of the object that `names_source` is a bound
    method of, when it has them). A learn handed out keeps its name's key (the name as heard
    and its other readings) until that name shows up among the known names, then records it;
    a known name without a key is matched by the key of its spelling.
    """

    def __init__(self, names_source: NamesSource, encoder: semantic.SentenceEncoder | None = None,
                 threshold: float = semantic.DEFAULT_THRESHOLD, period_s: float = 0.05,
                 confirm: ConfirmConfig | None = ConfirmConfig(),
                 pronunciations: PronunciationsSource | None = None,
                 record_pronunciation: Callable[[str, str], None] | None = None):
        super().__init__()
        self._names_source = names_source
        owner = getattr(names_source, "__self__", None)
        self._pronunciations = pronunciations or getattr(owner, "pronunciations", None)
        self._record = record_pronunciation or getattr(owner, "set_pronunciation", None)
        self._pending: dict[str, str] = {}  # learned name -> key, until the store has the name
        self._confirm = confirm
        self._encoder = encoder
        self._threshold = threshold
        self._transcript = self.DeclareAbstractInputPort("transcript", AbstractValue.Make(Transcript()))
        self._command = self.DeclareAbstractState(AbstractValue.Make(Interpretation()))
        self._names = self.DeclareAbstractState(AbstractValue.Make(list(names_source()[0])))
        self.DeclareAbstractOutputPort(
            "command", lambda: AbstractValue.Make(Interpretation()),
            lambda context, out: out.set_value(context.get_abstract_state(self._command).get_value()),
            prerequisites_of_calc={self.abstract_state_ticket(self._command)})
        self.DeclareAbstractOutputPort(
            "known_names", lambda: AbstractValue.Make(list()),
            lambda context, out: out.set_value(list(context.get_abstract_state(self._names).get_value())),
            prerequisites_of_calc={self.abstract_state_ticket(self._names)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)  # ExecuteForcedEvents: tests, scripts

    def keys(self, names: Sequence[str]) -> list[str]:
        """The pronunciation key of each name ('' where none is stored: made from the spelling)."""
        stored = self._pronunciations() if self._pronunciations is not None else {}
        return [stored.get(n) or self._pending.get(n, "") for n in names]

    def _record_pending(self, names: Sequence[str]) -> None:
        for name in [n for n in self._pending if n in names]:
            key = self._pending.pop(name)
            if self._record is not None:
                try:
                    self._record(name, key)
                except GraspDiagramError as err:  # the store refused: the key is made from the name
                    LOG.warning("could not record the pronunciation of %r: %s", name, err.problem)

    def _update(self, context, state) -> None:
        transcript: Transcript = self._transcript.Eval(context)
        held: Interpretation = context.get_abstract_state(self._command).get_value()
        if self._pending:
            self._record_pending(self._names_source()[0])
        if transcript.sequence < 0 or transcript.sequence == held.sequence:
            return
        names, embeddings = self._names_source()
        self._record_pending(names)
        keys = self.keys(names)
        if held.intent == CONFIRM:  # this transcript answers the question held
            result = interpret_answer(held, transcript, names, embeddings, threshold=self._threshold,
                                      encoder=self._encoder, confirm=self._confirm, keys=keys)
        else:
            result = interpret_transcript(transcript, names, embeddings, threshold=self._threshold,
                                          encoder=self._encoder, confirm=self._confirm, keys=keys)
        if result.ok and result.intent == LEARN and result.object:
            self._pending[" ".join(result.object.split())] = make_key(result.object, result.readings)
        state.get_mutable_abstract_state(self._command).set_value(replace(result, sequence=transcript.sequence))
        state.get_mutable_abstract_state(self._names).set_value(list(names))
