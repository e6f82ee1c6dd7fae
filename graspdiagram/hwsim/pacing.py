"""Runs hwsim against the wall clock and says when it cannot keep real time."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

from pydrake.systems.analysis import Simulator

log = logging.getLogger("graspdiagram.hwsim")

BEHIND = 0.95  # a window slower than this fraction of real time is reported


@dataclass
class PacingReport:
    simulated_s: float = 0.0
    wall_s: float = 0.0
    windows_behind: list[tuple[float, float]] = field(default_factory=list)  # (sim time, rate)
    interrupted: bool = False  # stopped by Ctrl-C (SIGINT) before the duration

    @property
    def realtime_factor(self) -> float:
        return self.simulated_s / self.wall_s if self.wall_s > 0 else 0.0


def run_paced(simulator: Simulator, duration: float, window: float = 1.0, report=log.warning,
              between=None, step: float = 0.05) -> PacingReport:
    """Advances `duration` simulated seconds at (at most) real time, in windows of `window`
    seconds; a window that ran slower than BEHIND x real time is reported (default: logged).
    Ctrl-C (SIGINT) ends the run early; the report then covers what ran.
    `between(context)`, where given, is called every `step` simulated seconds (e.g. hwsim's world
    server putting objects where a rehearsal asked)."""
    simulator.set_target_realtime_rate(1.0)
    context = simulator.get_mutable_context()
    start_t, start_wall = context.get_time(), time.monotonic()
    result = PacingReport()
    t = start_t
    try:
        while t < start_t + duration - 1e-9:
            t_next = min(t + window, start_t + duration)
            wall = time.monotonic()
            if between is None:
                simulator.AdvanceTo(t_next)
            else:
                while context.get_time() < t_next - 1e-9:
                    simulator.AdvanceTo(min(context.get_time() + step, t_next))
                    between(context)
            rate = (t_next - t) / max(time.monotonic() - wall, 1e-9)
            if rate < BEHIND:
                result.windows_behind.append((t_next, rate))
                message = f"hwsim cannot keep real time: {rate:.2f}x over {t:.1f}-{t_next:.1f} s (simulated)"
                report(message)
            t = t_next
    except KeyboardInterrupt:  # the way a run "until interrupted" ends: the report covers it
        result.interrupted = True
    result.simulated_s = context.get_time() - start_t
    result.wall_s = time.monotonic() - start_wall
    return result
