"""The wall clock that LCM stamps use: microseconds since the epoch, as drake-franka-driver's."""

from __future__ import annotations

import time


def wall_utime() -> int:
    """Now, in wall-clock microseconds since the epoch (an lcmt message's utime)."""
    return time.time_ns() // 1000


def wall_time() -> float:
    """Now, in wall-clock seconds since the epoch."""
    return time.time()
