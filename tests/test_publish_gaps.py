"""The command publish-gap meter, on a clock the test controls."""

from __future__ import annotations

import pytest

from graspdiagram.station.hardware.publish_gaps import PublishGaps


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_gaps_are_measured_between_publishes_and_a_pause_is_not_one():
    clock = FakeClock()
    gaps = PublishGaps(now=clock)
    assert gaps.summary()["publish_gap_ms_p50"] is None
    for t in (0.0, 0.01, 0.02, 0.03):
        clock.t = t
        gaps.published()
    gaps.pause()  # the gate holds for 5 s: not a gap
    for t in (5.0, 5.01, 5.09):
        clock.t = t
        gaps.published()
    s = gaps.summary()
    assert s["publish_gaps"] == 5
    assert s["publish_gap_ms_p50"] == pytest.approx(10.0)
    assert s["publish_gap_ms_max"] == pytest.approx(80.0)
    gaps.reset()
    assert gaps.summary()["publish_gaps"] == 0

