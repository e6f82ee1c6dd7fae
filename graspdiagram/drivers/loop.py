"""Running a bridge: pump LCM, tick, wait for the next period (by the monotonic clock)."""

from __future__ import annotations

import time
from typing import Callable, Protocol


class Tickable(Protocol):
    def tick(self) -> None: ...


def run_bridge(lcm, bridge: Tickable, rate_hz: float, duration: float | None = None,
               keep_going: Callable[[], bool] = lambda: True) -> int:
    """Ticks `bridge` at `rate_hz` (a backend whose read blocks until the robot's next cycle
    paces itself: the loop then never sleeps) for `duration` seconds or until keep_going()
    turns false; returns the number of ticks."""
    period = 1.0 / rate_hz
    start = next_tick = time.monotonic()
    ticks = 0
    while keep_going() and (duration is None or time.monotonic() - start < duration):
        lcm.HandleSubscriptions(0)
        bridge.tick()
        ticks += 1
        next_tick = max(next_tick + period, time.monotonic() - period)
        wait = next_tick - time.monotonic()
        if wait > 0:
            time.sleep(wait)
    return ticks
