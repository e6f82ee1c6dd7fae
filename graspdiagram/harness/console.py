"""The imitation diagram driven from a console, for the real arm (and rehearsals against
graspdiagram hwsim): requests typed, recorded or spoken into the microphone come in; the robot's
outcomes go out, one line each. No simulated person and no ground truth: the person in front of
the camera teaches, and the picks are reported as the robot saw them.

    lines (stdin) ─► ConsoleRequests (a thread) ─► queue ─► run_console ─► ImitationSession.say

A typed line is a request (Voice.TEXT), or, with the microphone, an empty line records one
(Voice.AUDIO through Whisper); "quit" or the end of the input stops once the robot is idle.
"""

from __future__ import annotations

import enum
import queue
import threading
from typing import Callable, Iterable

from graspdiagram.errors import GraspDiagramError
from graspdiagram.harness.imitation_session import ImitationSession, RequestRow
from graspdiagram.language.audio import AudioClip

QUIT = "quit"


class ConsoleVoice(enum.Enum):
    TEXT = "text"  # each line typed is a request, as heard
    MIC = "mic"  # each empty line records one request from the microphone


class ConsoleRequests:
    """Reads `lines` in a thread (a console blocks) into a queue of utterances; None ends it."""

    def __init__(self, lines: Iterable[str], voice: ConsoleVoice,
                 record: Callable[[], AudioClip] | None = None, first: Iterable[AudioClip] = ()):
        if voice is ConsoleVoice.MIC and record is None:
            raise ValueError("ConsoleVoice.MIC needs record")  # a programming error
        self.queue: queue.Queue = queue.Queue()
        for clip in first:
            self.queue.put(clip)
        self._lines, self._voice, self._record = lines, voice, record
        self._thread = threading.Thread(target=self._read, name="console-requests", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for line in self._lines:
                text = line.strip()
                if text.lower() == QUIT:
                    break
                if self._voice is ConsoleVoice.MIC and not text:
                    try:
                        self.queue.put(self._record())
                    except GraspDiagramError as err:  # no microphone: said, and the console goes on
                        self.queue.put(err)
                elif text:
                    self.queue.put(text)
        finally:
            self.queue.put(None)


def run_console(session: ImitationSession, requests: ConsoleRequests, say=print,
                idle_step_s: float = 0.1) -> list[RequestRow]:
    """Keeps the diagram running in real time (the robot holding between requests) and carries
    out each request in turn; returns one row per request."""
    rows: list[RequestRow] = []
    while True:
        try:
            item = requests.queue.get_nowait()
        except queue.Empty:
            session.settle(idle_step_s)
            continue
        if item is None:
            return rows
        if isinstance(item, GraspDiagramError):
            say(f"  could not record: {item}")
            continue
        say(f"request: {item if isinstance(item, str) else item.source} ...")
        row = session.say(item, source=item if isinstance(item, str) else item.source)
        say(f"  {row.result}: {row.message}" + (f" (heard {row.heard!r})" if row.heard else ""))
        rows.append(row)
