"""drake-franka-driver's rules for commands, shared by the arm bridges.

A command counts while |now - utime| <= expiry by the wall clock (utime in microseconds, as
drake-franka-driver compares it with system_clock). Without a command that counts the arm
holds: HoldLatch keeps the joints measured when the hold began, so a held arm neither drifts
with each new measurement nor jumps back to an old target. Condition logs each change of what
a bridge is doing once (a 1 kHz loop must not log every cycle).
"""

from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger("graspdiagram.drivers")


def command_age(utime: int, now: float) -> float:
    """Seconds between a message's wall-clock utime and now (negative: stamped ahead)."""
    return now - utime * 1e-6


def is_fresh(utime: int, now: float, expiry: float) -> bool:
    return utime != 0 and abs(command_age(utime, now)) <= expiry


class HoldLatch:
    """The joint positions to hold: latched from the measurement when a hold begins."""

    def __init__(self):
        self.q: np.ndarray | None = None

    def target(self, q_measured: np.ndarray) -> np.ndarray:
        if self.q is None:
            self.q = np.array(q_measured, float)
        return self.q

    def release(self) -> None:
        self.q = None


class Condition:
    """What a bridge is doing ("running", "holding: stale command", ...), logged when it
    changes (errors for refusals, warnings for holds), with the detail of that moment (a
    command's age); `text` holds the state, `detail` the detail logged with it."""

    def __init__(self, name: str):
        self.name, self.text, self.detail = name, "", ""

    def set(self, text: str, detail: str = "", level: int = logging.INFO) -> None:
        if text != self.text:
            log.log(level, "%s: %s%s", self.name, text, f" ({detail})" if detail else "")
            self.text, self.detail = text, detail
