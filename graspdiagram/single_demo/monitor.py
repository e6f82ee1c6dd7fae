"""AttemptMonitor: the robot's own verdict on each single-demo grasp attempt, inside the diagram.

It watches the servo's status. A new attempt number starts a record; while the servo closes,
lifts and holds, the monitor samples what the robot itself measures: the gripper's height and
width. The attempt ends when the servo is DONE and has held `hold_after_lift` s, when the servo
FAILED, or at `attempt_timeout`; the verdict (an AttemptResult: lifted and held with the fingers
stopped on something, by station/grasp_check.py's judge_pick(by_gripper=True)) is appended to
the `results` output, which tells the supervisor the attempt is over.

Whether the OBJECT rose is not the robot's to know: a run's harness judges that on the world's
true poses (harness/single_demo_runner.py), with the same judge.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from graspdiagram.control.servo import Phase, ServoStatus
from graspdiagram.perception.grasp_net_system import GraspActivation
from graspdiagram.station import ports
from graspdiagram.station.grasp_check import GraspOutcome, PickSamples, judge_pick


@dataclass(frozen=True)
class MonitorConfig:
    period: float = 0.1  # s between samples
    hold_after_lift: float = 1.0  # s the lifted object must stay up once the servo is DONE
    attempt_timeout: float = 60.0  # s of simulation per attempt


@dataclass
class AttemptResult:
    attempt: int
    outcome: GraspOutcome
    phase: str  # the servo's phase at the end
    reason: str  # the servo's reason where it FAILED
    servo_seconds: float | None  # attempt start to the servo's convergence
    frame_ms: list[float] = field(default_factory=list)  # network time of each frame seen
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0

    def as_dict(self) -> dict:
        return {
            "success": self.outcome.success,
            "reason": self.reason if self.phase == Phase.FAILED.value else self.outcome.reason,
            "phase": self.phase,
            "servo_seconds": self.servo_seconds,
            "sim_seconds": self.sim_seconds,
            "wall_seconds": self.wall_seconds,
        }


@dataclass
class _Watch:
    """The attempt being watched (None: between attempts)."""

    attempt: int
    started: float
    wall_started: float
    samples: PickSamples | None = None  # the gripper's height ("gripper") and width, from the close on
    done_at: float | None = None
    frame_ms: tuple = ()
    last_frame: float = -1.0


@dataclass
class _MonitorState:
    watch: _Watch | None = None
    last_attempt: int = -1
    results: tuple = ()


GRIPPER = "gripper"  # the samples' one height: the gripper's


class AttemptMonitor(LeafSystem):
    """Inputs: status (ServoStatus), activation (GraspActivation), ee_pose, gripper_state.
    Output: results (tuple of AttemptResult, one per finished attempt, in order)."""

    def __init__(self, config: MonitorConfig = MonitorConfig()):
        super().__init__()
        self._config = config
        self._status = self.DeclareAbstractInputPort("status", AbstractValue.Make(ServoStatus()))
        self._activation = self.DeclareAbstractInputPort("activation", AbstractValue.Make(GraspActivation()))
        self._ee_pose = self.DeclareAbstractInputPort(ports.EE_POSE, AbstractValue.Make(RigidTransform()))
        self._gripper = self.DeclareVectorInputPort(ports.GRIPPER_STATE, 3)
        self._state = self.DeclareAbstractState(AbstractValue.Make(_MonitorState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period, 0.0, self._update)
        self.DeclareAbstractOutputPort("results", lambda: AbstractValue.Make(()), self._calc_results,
                                       {self.abstract_state_ticket(self._state)})

    def _height(self, context) -> dict[str, float]:
        """The gripper's height: what rises with a held object."""
        return {GRIPPER: float(self._ee_pose.Eval(context).translation()[2])}

    def _update(self, context, state) -> None:
        t = context.get_time()
        s: _MonitorState = replace(context.get_abstract_state(int(self._state)).get_value())
        status: ServoStatus = self._status.Eval(context)
        if status.attempt != s.last_attempt and status.attempt >= 0:
            s.last_attempt = status.attempt
            s.watch = _Watch(status.attempt, t, time.perf_counter())
        if s.watch is not None:
            w = replace(s.watch)
            finished = self._sample(context, w, status, t)
            s.watch = None if finished else w
            if finished:
                s.results = s.results + (self._judge(w, status, t),)
        state.get_mutable_abstract_state(int(self._state)).set_value(s)

    def _sample(self, context, w: _Watch, status: ServoStatus, t: float) -> bool:
        """Records one sample; True when the attempt is over."""
        activation: GraspActivation = self._activation.Eval(context)
        if activation.valid and activation.frame_time != w.last_frame and activation.frame_time >= w.started:
            w.frame_ms, w.last_frame = w.frame_ms + (activation.forward_ms,), activation.frame_time
        if status.phase in (Phase.CLOSE, Phase.LIFT, Phase.DONE):
            if w.samples is None:  # the gripper rises from where it closes
                w.samples = PickSamples(GRIPPER, rest=self._height(context))
            w.samples = w.samples.with_sample(t, self._height(context), float(self._gripper.Eval(context)[0]))
        if status.phase == Phase.DONE and w.done_at is None:
            w.done_at = t
        held_long_enough = w.done_at is not None and t - w.done_at >= self._config.hold_after_lift - 1e-9
        return status.phase == Phase.FAILED or held_long_enough or t - w.started >= self._config.attempt_timeout

    def _judge(self, w: _Watch, status: ServoStatus, t: float) -> AttemptResult:
        outcome = judge_pick(w.samples or PickSamples(GRIPPER, rest={GRIPPER: 0.0}), by_gripper=True)
        if status.phase == Phase.FAILED:
            outcome = GraspOutcome(False, status.reason, outcome.lift_height, outcome.held_seconds)
        elif status.phase != Phase.DONE:
            outcome = GraspOutcome(False, f"attempt timed out in phase {status.phase.value}",
                                   outcome.lift_height, outcome.held_seconds)
        servo_seconds = status.converged_at - status.attempt_start if status.converged_at is not None else None
        return AttemptResult(w.attempt, outcome, status.phase.value, status.reason, servo_seconds, list(w.frame_ms),
                             t - w.started, time.perf_counter() - w.wall_started)

    def _calc_results(self, context, output) -> None:
        output.set_value(context.get_abstract_state(int(self._state)).get_value().results)
