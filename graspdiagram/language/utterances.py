"""Where spoken requests enter a diagram: an inbox the world speaks into, and the LeafSystem
that hears it.

    person / microphone / script --say()--> Inbox --poll--> UtteranceSource ─► audio (AudioClip)
                                                                          └─► transcript (Transcript)

A clip goes out on `audio` for the SpeechRecognizer; a text (quick runs, no ASR) goes out on
`transcript` as if already recognised, for the CommandInterpreter. Each new utterance carries
a new sequence number, so the systems downstream tell it from the last one. The inbox is the
boundary with the world outside the simulation (a person, a microphone thread): the source
system polls it in a periodic update and holds what it heard in its own state, so the diagram
stays the only owner of its state.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from graspdiagram.inbox import Inbox
from graspdiagram.language.asr import Transcript
from graspdiagram.language.audio import AudioClip


@dataclass(frozen=True)
class Heard:
    """The last utterance taken from the inbox, and when (simulation time)."""

    clip: AudioClip = AudioClip()
    transcript: Transcript = Transcript()
    sequence: int = -1
    at: float = 0.0


class UtteranceSource(LeafSystem):
    """Outputs `audio` (AudioClip) and `transcript` (Transcript): the last utterance heard
    (one per poll), each with a new sequence number; `heard` (Heard) says when."""

    def __init__(self, inbox: Inbox[AudioClip | str], period_s: float = 0.05):
        super().__init__()
        self.inbox = inbox
        self._state = self.DeclareAbstractState(AbstractValue.Make(Heard()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._poll)
        held = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort("audio", lambda: AbstractValue.Make(AudioClip()),
                                       lambda c, v: v.set_value(self.heard(c).clip), held)
        self.DeclareAbstractOutputPort("transcript", lambda: AbstractValue.Make(Transcript()),
                                       lambda c, v: v.set_value(self.heard(c).transcript), held)
        self.DeclareAbstractOutputPort("heard", lambda: AbstractValue.Make(Heard()),
                                       lambda c, v: v.set_value(self.heard(c)), held)

    def heard(self, context) -> Heard:
        return context.get_abstract_state(self._state).get_value()

    def _poll(self, context, state) -> None:
        utterance = self.inbox.take()
        if utterance is None:
            return
        last = self.heard(context)
        sequence = last.sequence + 1
        if isinstance(utterance, str):
            heard = Heard(last.clip, Transcript(text=utterance, sequence=sequence), sequence, context.get_time())
        else:
            heard = Heard(replace(utterance, sequence=sequence), last.transcript, sequence, context.get_time())
        state.get_mutable_abstract_state(self._state).set_value(heard)
