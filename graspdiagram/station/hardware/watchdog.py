"""The hardware station's watchdog: stale or wrong driver data -> a latched hold and a fault.

FaultMonitor checks every `check_period`, by its clock (station/hardware/clock.py: the wall
clock with a real arm):
  - each status stream (arm, gripper) is older than its limit by its utime (drake-franka-driver
    and the Franka Hand driver stamp system_clock microseconds), or stamped further ahead of
    this clock than the limit (the peers' clocks disagree: a wrong hardware.clock or time_scale);
  - each camera stream has delivered no new frame within its limit (frames count on arrival:
    a camera's own stamps need not share this clock);
  - the arm reports another control mode than the station commands, or a robot mode that
    ends motion (reflex, user stop, automatic error recovery).
Any of these latches a fault: `holding` turns true at once, `fault` names what happened and the
log gets an error. A latched fault is put down to the diagram where the monitor's own gap since
its previous check exceeded the limit it tripped (the station stalled: it could not have seen
a fresh message), else to the peer; `faults` (a FaultTally beside the state, for benches)
counts them. The fault clears only on a rising edge of `fault_reset` while every check
passes. Before a stream's first message the monitor holds without latching (`fault` says what
it waits for) and starts by itself when everything has arrived.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from graspdiagram.station import ports
from graspdiagram.station.hardware.clock import Clock

log = logging.getLogger("graspdiagram.hardware")

# lcmt_panda_status robot modes that end motion (drake-franka-driver's copies of franka::RobotMode)
STOPPED_ROBOT_MODES = {4: "reflex", 5: "user stopped", 6: "automatic error recovery"}


@dataclass(frozen=True)
class StatusStream:
    """A status channel whose messages carry a utime on the monitor's clock."""

    name: str  # input port name
    channel: str
    model: object  # an empty message of its type
    age_limit: float
    control_mode: int | None = None  # lcmt_panda_status.control_mode expected (0 in a message: unknown)


@dataclass(frozen=True)
class FrameStream:
    """A channel of frames counted on arrival (cameras)."""

    name: str
    channel: str
    model: object
    age_limit: float


class FaultTally:
    """The faults latched, each put down to the diagram (the station's own stall) or the peer.
    A measurement beside the diagram's state (not restored with a context)."""

    def __init__(self):
        self.latched: list[dict] = []

    def add(self, cause: str, what: str, time: float, check_gap_s: float | None) -> None:
        self.latched.append({"cause": cause, "fault": what, "time": time, "check_gap_s": check_gap_s})

    def summary(self) -> dict:
        return {"diagram": sum(f["cause"] == "diagram" for f in self.latched),
                "peer": sum(f["cause"] == "peer" for f in self.latched), "latched": list(self.latched)}


@dataclass(frozen=True)
class MonitorState:
    started: float | None = None  # clock time of the first check
    checked: float | None = None  # clock time of the last check
    fault: str = ""  # latched
    fault_time: float | None = None  # simulation time at which it latched
    waiting: str = ""
    reset_input: float = 0.0
    frames: dict = field(default_factory=dict)  # stream name -> (last stamp, clock time it arrived)


def _frame_stamp(message) -> tuple:
    header = getattr(message, "header", None)
    return (header.seq, header.utime) if header is not None else (message.utime,)


class FaultMonitor(LeafSystem):
    """Inputs: one abstract port per stream (Python LCM messages), fault_reset (1).
    Outputs: fault (str, "" when all is well), holding (bool), fault_time (float|None).
    `clock`: the Clock that the status stamps share (asked with this system's context)."""

    def __init__(self, statuses: list[StatusStream], frames: list[FrameStream], period: float, clock: Clock):
        super().__init__()
        self._statuses, self._frames, self._clock = statuses, frames, clock
        self.faults = FaultTally()
        self._inputs = {s.name: self.DeclareAbstractInputPort(s.name, AbstractValue.Make(s.model))
                        for s in (*statuses, *frames)}
        self._reset = self.DeclareVectorInputPort(ports.FAULT_RESET, 1)
        self._state = self.DeclareAbstractState(AbstractValue.Make(MonitorState()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareAbstractOutputPort(ports.FAULT, lambda: AbstractValue.Make(""), self._calc_fault,
                                       prerequisites_of_calc={self.all_state_ticket()})
        self.DeclareAbstractOutputPort("holding", lambda: AbstractValue.Make(True), self._calc_holding,
                                       prerequisites_of_calc={self.all_state_ticket()})

    def monitor_state(self, context) -> MonitorState:
        return context.get_abstract_state(int(self._state)).get_value()

    def _problems(self, context, now: float, state: MonitorState) -> tuple[list[tuple[str, float]], list[str], dict]:
        """(each problem and the limit it broke), what is awaited, the frames' arrivals."""
        problems, waiting, frames = [], [], dict(state.frames)
        for stream in self._statuses:
            message = self._inputs[stream.name].Eval(context)
            if message.utime == 0:
                waiting.append(f"no {stream.name} on {stream.channel} yet")
                continue
            age = now - message.utime * 1e-6
            if age > stream.age_limit:
                problems.append((f"{stream.name} on {stream.channel} is {age:.3f} s old (limit {stream.age_limit:.3f} s)",
                                 stream.age_limit))
            elif age < -stream.age_limit:  # never fresh: its clock is not this one
                problems.append((f"{stream.name} on {stream.channel} is stamped {-age:.3f} s ahead of this clock "
                                 f"(limit {stream.age_limit:.3f} s): the clocks disagree", float("inf")))
            mode = getattr(message, "control_mode", 0)
            if stream.control_mode is not None and mode not in (0, stream.control_mode):
                problems.append((f"mode mismatch: {stream.channel} reports control mode {mode}, "
                                 f"the station commands mode {stream.control_mode}", float("inf")))
            robot_mode = STOPPED_ROBOT_MODES.get(getattr(message, "robot_mode", 0))
            if stream.control_mode is not None and robot_mode:
                problems.append((f"{stream.channel} reports robot mode '{robot_mode}'", float("inf")))
        for stream in self._frames:
            stamp = _frame_stamp(self._inputs[stream.name].Eval(context))
            last = frames.get(stream.name)
            if stamp[-1] != 0 and (last is None or last[0] != stamp):
                frames[stream.name] = last = (stamp, now)
            if last is None:
                waiting.append(f"no frames on {stream.channel} yet")
            elif now - last[1] > stream.age_limit:
                problems.append((f"no frame on {stream.channel} for {now - last[1]:.3f} s (limit {stream.age_limit:.3f} s)",
                                 stream.age_limit))
        return problems, waiting, frames

    def _update(self, context, state):
        old = self.monitor_state(context)
        now = self._clock.now(context)
        started = old.started if old.started is not None else now
        problems, waiting, frames = self._problems(context, now, old)
        reset_value = float(self._reset.Eval(context)[0]) if self._reset.HasValue(context) else 0.0
        reset_edge = reset_value > 0.5 >= old.reset_input
        fault, fault_time = old.fault, old.fault_time
        if fault and reset_edge and not problems and not waiting:
            log.info("hardware fault cleared by fault_reset: %s", fault)
            fault, fault_time = "", None
        elif not fault and problems:
            fault, fault_time = "; ".join(p for p, _ in problems), context.get_time()
            gap = now - old.checked if old.checked is not None else None
            stalled = gap is not None and gap > min(limit for _, limit in problems)
            self.faults.add("diagram" if stalled else "peer", fault, fault_time, gap)
            log.error("hardware fault, holding the arm: %s%s", fault,
                      f" (the station itself stalled {gap:.3f} s)" if stalled else "")
        new = MonitorState(started=started, checked=now, fault=fault, fault_time=fault_time,
                           waiting="waiting: " + "; ".join(waiting) if waiting else "",
                           reset_input=reset_value, frames=frames)
        state.get_mutable_abstract_state(int(self._state)).set_value(new)

    def _calc_fault(self, context, output):
        state = self.monitor_state(context)
        output.set_value(state.fault or state.waiting)

    def _calc_holding(self, context, output):
        state = self.monitor_state(context)
        output.set_value(bool(state.fault or state.waiting) or state.started is None)
