"""The imitation console's request reader and loop, with a fake session (the whole console runs
against hwsim in tests/test_hwsim_two_process.py)."""

import numpy as np
import pytest

from graspdiagram.errors import AudioError
from graspdiagram.harness.console import ConsoleRequests, ConsoleVoice, run_console
from graspdiagram.harness.imitation_session import RequestRow
from graspdiagram.language.audio import AudioClip


class FakeSession:
    def __init__(self):
        self.said, self.settled = [], 0.0

    def settle(self, seconds):
        self.settled += seconds

    def say(self, utterance, source=""):
        self.said.append(utterance)
        return RequestRow("said", source, "", result="done", message="ok")


def _drain(requests):
    items = []
    while (item := requests.queue.get(timeout=5)) is not None:
        items.append(item)
    return items


def test_typed_lines_are_requests_until_quit():
    requests = ConsoleRequests(iter(["pick up the mug\n", "\n", "  learn the cup \n", "QUIT\n", "never read\n"]),
                               ConsoleVoice.TEXT)
    assert _drain(requests) == ["pick up the mug", "learn the cup"]


def test_with_the_microphone_an_empty_line_records_and_a_failed_recording_is_said():
    clip = AudioClip(np.zeros(1600, np.float32), source="microphone test")
    results = iter([clip, AudioError("no audio input device found", "plug in a microphone")])

    def record():
        result = next(results)
        if isinstance(result, Exception):
            raise result
        return result

    first = AudioClip(np.zeros(800, np.float32), source="mine.wav")
    requests = ConsoleRequests(iter(["\n", "\n"]), ConsoleVoice.MIC, record=record, first=[first])
    items = _drain(requests)
    assert items[0] is first and items[1] is clip and isinstance(items[2], AudioError)


def test_the_microphone_needs_a_recorder():
    with pytest.raises(ValueError):
        ConsoleRequests(iter([]), ConsoleVoice.MIC)


def test_the_loop_carries_out_each_request_in_turn_and_says_what_it_does():
    session, lines = FakeSession(), []
    requests = ConsoleRequests(iter(["pick up the mug", "quit"]), ConsoleVoice.TEXT)
    rows = run_console(session, requests, say=lines.append)
    assert session.said == ["pick up the mug"] and [r.result for r in rows] == ["done"]
    assert any("request: pick up the mug" in line for line in lines)
