"""Runs hwsim against the wall clock, at real time or a fraction of it (the scenario's
hardware.time_scale), and says when it cannot keep that pace."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pydrake.systems.analysis import Simulator

log = logging.getLogger("graspdiagram.hwsim")

BEHIND = 0.95  # a window slower than this fraction of its target rate is reported


@dataclass
class PacingReport:
    rate: float = 1.0  # the target: simulated seconds per wall second
    simulated_s: float = 0.0
    wall_s: float = 0.0
    windows_behind: list[tuple[float, float]] = field(default_factory=list)  # (sim time, x real time)
    interrupted: bool = False  # stopped by Ctrl-C (SIGINT) before the duration

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second over the run (the target is `rate`)."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else 0.0


def run_paced(simulator: Simulator, duration: float, window: float = 1.0, report=log.warning,
              between=None, step: float = 0.05, rate: float = 1.0,
              wall_clock: Callable[[], float] = time.monotonic) -> PacingReport:
    """Advances `duration` simulated seconds at (at most) `rate` x real time (the simulator's
    own pacing), in windows of `window` simulated seconds; a window that ran slower than
    BEHIND x rate is reported (default: logged). Ctrl-C (SIGINT) ends the run early; the report
    then covers what ran. `between(context)`, where given, is called every `step` simulated
    seconds (e.g. hwsim's world server putting objects where a rehearsal asked). `wall_clock`
    (steady seconds) times the windows; tests give their own."""
    simulator.set_target_realtime_rate(rate)
    simulator.ResetStatistics()  # paced from now: time spent before (a start-up) is not made up by a pause
    context = simulator.get_mutable_context()
    start_t, start_wall = context.get_time(), wall_clock()
    result = PacingReport(rate=rate)
    t = start_t
    try:
        while t < start_t + duration - 1e-9:
            t_next = min(t + window, start_t + duration)
            wall = wall_clock()
            if between is None:
                simulator.AdvanceTo(t_next)
            else:
                while context.get_time() < t_next - 1e-9:
                    simulator.AdvanceTo(min(context.get_time() + step, t_next))
                    between(context)
            achieved = (t_next - t) / max(wall_clock() - wall, 1e-9)
            if achieved < BEHIND * rate:
                result.windows_behind.append((t_next, achieved))
                target = "" if rate == 1.0 else f" at {rate:.2f}x"
                report(f"hwsim cannot keep real time{target}: {achieved:.2f}x over {t:.1f}-{t_next:.1f} s (simulated)")
            t = t_next
    except KeyboardInterrupt:  # the way a run "until interrupted" ends: the report covers it
        result.interrupted = True
    result.simulated_s = context.get_time() - start_t
    result.wall_s = wall_clock() - start_wall
    return result
