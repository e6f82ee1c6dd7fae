"""The clocks that stamp LCM messages and judge their freshness, on both sides of the bus.

Every stamp (an lcmt message's utime, microseconds) and every age or expiry check asks one Clock
with the asking system's context (`clock.now(context)`, seconds), so that what a real-time run
must do (hold on a stale stream, drop an expired command) can be checked on a clock a test
controls:
  WallClock        the wall clock, as drake-franka-driver's: a real arm, or hwsim in its own
                   process. rate < 1 slows a rehearsal down: rehearsal seconds are rate x wall
                   seconds since the Unix epoch (every process on the host agrees), hwsim and the
                   diagram are paced at rate x real time, and every limit counts rehearsal seconds.
  SimulationClock  the simulated time plus a fixed epoch: hwsim and the hardware diagram in ONE
                   simulator (memq), as deterministic as a simulation, at the real limits.
clock_for(config) is the scenario's (hardware.clock, hardware.time_scale). The drivers
(graspdiagram.drivers, not Drake systems) read wall_time / wall_utime directly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from graspdiagram.errors import ScenarioError
from graspdiagram.scenario import HardwareConfig

WALL, SIMULATION = "wall", "simulation"  # hardware.clock
# The simulation clock's time 0, in seconds since the Unix epoch (2001-09-09): a stamp is never
# 0 (the watchdog's "no message yet"), and a wall-clock stamp reads as years off, not fresh.
SIMULATION_EPOCH = 1.0e9


def wall_utime() -> int:
    """Now, in wall-clock microseconds since the epoch (an lcmt message's utime)."""
    return time.time_ns() // 1000


def wall_time() -> float:
    """Now, in wall-clock seconds since the epoch."""
    return time.time()


class Clock(Protocol):
    def now(self, context) -> float:
        """Seconds since this clock's epoch, for the system whose context is given."""
        ...


def utime(clock: Clock, context) -> int:
    """The clock's now as an lcmt message's utime (microseconds)."""
    return round(clock.now(context) * 1e6)


@dataclass(frozen=True)
class WallClock:
    """The wall clock (`source`: wall seconds since the Unix epoch; tests give their own),
    scaled by `rate` (1: real time; r < 1: a rehearsal slowed to r x real time). The context
    is not read: any system, or none, gets the same time."""

    rate: float = 1.0
    source: Callable[[], float] = time.time

    def now(self, context=None) -> float:
        return self.rate * self.source()


@dataclass(frozen=True)
class SimulationClock:
    """The simulated time of the context asking, plus `epoch`: for systems in one simulator
    (their contexts share the root's time), never across processes."""

    epoch: float = SIMULATION_EPOCH

    def now(self, context) -> float:
        return self.epoch + context.get_time()


def clock_for(config: HardwareConfig) -> Clock:
    """The scenario's clock (hardware.clock, hardware.time_scale); refuses what would mix clocks."""
    if config.clock not in (WALL, SIMULATION):
        raise ScenarioError(f"hardware.clock must be '{WALL}' or '{SIMULATION}', not {config.clock!r}",
                            f"set hardware.clock to '{WALL}' (a real arm, hwsim in its own process) or "
                            f"'{SIMULATION}' (hwsim and the station in one simulator)")
    if not 0 < config.time_scale <= 1:
        raise ScenarioError(f"hardware.time_scale must be in (0, 1], not {config.time_scale}",
                            "set it to 1.0 for a real arm, or e.g. 0.25 to slow a rehearsal down")
    if config.clock == SIMULATION:
        if config.time_scale != 1.0:
            raise ScenarioError("hardware.time_scale slows the wall clock; the simulation clock has no rate",
                                "leave hardware.time_scale at 1.0 with hardware.clock: simulation")
        return SimulationClock()
    return WallClock(config.time_scale)
