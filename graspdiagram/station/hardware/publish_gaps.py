"""How evenly the hardware station's arm commands go out: the wall-clock gaps between
successive publishes, what a real arm's driver sees (drake-franka-driver stops the arm when a
command is older than its --expire_sec, 0.1 s by default; a Gen3 expects 40-100 Hz).

A measurement beside the diagram, not part of its state: the publisher records, benches read
`summary()` into their JSON (`control`)."""

from __future__ import annotations

import threading
import time
from array import array

import numpy as np


class PublishGaps:
    """Wall-clock gaps between publishes while the stream is live. A pause the station means
    (the command gate holding: nothing is published) ends the current run of gaps rather than
    counting as one: `pause()` there."""

    def __init__(self, now=time.monotonic):
        self._now = now
        self._last: float | None = None
        self._gaps = array("d")
        self._lock = threading.Lock()  # benches read while the diagram runs

    def published(self) -> None:
        t = self._now()
        with self._lock:
            if self._last is not None:
                self._gaps.append(t - self._last)
            self._last = t

    def pause(self) -> None:
        with self._lock:
            self._last = None

    def reset(self) -> None:
        """Forget what was measured (a bench measures from the start of its trials)."""
        with self._lock:
            self._last, self._gaps = None, array("d")

    def summary(self) -> dict:
        """p50 / p99 / max of the gaps (ms), how many; None where nothing was published twice."""
        with self._lock:
            gaps = np.frombuffer(self._gaps, dtype=float).copy() * 1e3
        if len(gaps) == 0:
            return {"publish_gaps": 0, "publish_gap_ms_p50": None, "publish_gap_ms_p99": None,
                    "publish_gap_ms_max": None}
        return {"publish_gaps": int(len(gaps)), "publish_gap_ms_p50": float(np.percentile(gaps, 50)),
                "publish_gap_ms_p99": float(np.percentile(gaps, 99)), "publish_gap_ms_max": float(gaps.max())}
