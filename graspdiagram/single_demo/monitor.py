"""AttemptMonitor: judges each single-demo grasp attempt inside the diagram.

It watches the servo's status. A new attempt number starts a record; while the servo closes,
lifts and holds, the monitor samples the object's height (the plant's true body poses, in
simulation) and the gripper's width; the attempt ends when the servo is DONE and the object has
been held `hold_after_lift` s, when the servo FAILED, or at `attempt_timeout`. The verdict (an
AttemptResult, judged by station/grasp_check.py) is appended to the `results` output.

Without body poses (a hardware station) the object cannot be seen to rise: an attempt then
succeeds when the servo lifted and held with the fingers stopped on something (not shut).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from graspdiagram.control.servo import Phase, ServoStatus
from graspdiagram.perception.grasp_net_system import GraspActivation
from graspdiagram.station import ports
from graspdiagram.station.grasp_check import GraspOutcome, GraspRecorder, judge_grasp, judge_held_by_gripper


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
            "lift_height": self.outcome.lift_height,
            "held_seconds": self.outcome.held_seconds,
            "position_error": self.outcome.position_error,
            "angle_error": self.outcome.angle_error,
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
    recorder: GraspRecorder
    X_OG_executed: np.ndarray | None = None
    done_at: float | None = None
    frame_ms: tuple = ()
    last_frame: float = -1.0


@dataclass
class _MonitorState:
    watch: _Watch | None = None
    last_attempt: int = -1
    results: tuple = ()


class AttemptMonitor(LeafSystem):
    """Inputs: status (ServoStatus), activation (GraspActivation), ee_pose, gripper_state, and
    in simulation body_poses (leave it unconnected on hardware).
    Output: results (tuple of AttemptResult, one per finished attempt, in order)."""

    def __init__(self, object_body_index: int | None = None, X_OG_reference: np.ndarray | None = None,
                 config: MonitorConfig = MonitorConfig()):
        """object_body_index: the object's body in the plant's body_poses (None: judge by the
        gripper alone); X_OG_reference: the object's reference grasp, for the grasp error."""
        super().__init__()
        self._body, self._X_OG_reference, self._config = object_body_index, X_OG_reference, config
        self._status = self.DeclareAbstractInputPort("status", AbstractValue.Make(ServoStatus()))
        self._activation = self.DeclareAbstractInputPort("activation", AbstractValue.Make(GraspActivation()))
        self._ee_pose = self.DeclareAbstractInputPort(ports.EE_POSE, AbstractValue.Make(RigidTransform()))
        self._gripper = self.DeclareVectorInputPort(ports.GRIPPER_STATE, 3)
        self._body_poses = self.DeclareAbstractInputPort(ports.BODY_POSES, AbstractValue.Make([RigidTransform()]))
        self._state = self.DeclareAbstractState(AbstractValue.Make(_MonitorState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period, 0.0, self._update)
        self.DeclareAbstractOutputPort("results", lambda: AbstractValue.Make(()), self._calc_results,
                                       {self.abstract_state_ticket(self._state)})

    def _object_pose(self, context) -> RigidTransform | None:
        if self._body is None or not self._body_poses.HasValue(context):
            return None
        return self._body_poses.Eval(context)[self._body]

    def _height(self, context) -> float:
        """The object's height (simulation), else the gripper's (what rises with a held object)."""
        X_WO = self._object_pose(context)
        return float((X_WO if X_WO is not None else self._ee_pose.Eval(context)).translation()[2])

    def _update(self, context, state) -> None:
        t = context.get_time()
        s: _MonitorState = replace(context.get_abstract_state(int(self._state)).get_value())
        status: ServoStatus = self._status.Eval(context)
        if status.attempt != s.last_attempt and status.attempt >= 0:
            s.last_attempt = status.attempt
            s.watch = _Watch(status.attempt, t, time.perf_counter(), GraspRecorder(z_rest=self._height(context)))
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
            width = float(self._gripper.Eval(context)[0])
            w.recorder = replace(w.recorder, times=w.recorder.times + [t],
                                 heights=w.recorder.heights + [self._height(context)],
                                 widths=w.recorder.widths + [width])
            X_WO = self._object_pose(context)
            if w.X_OG_executed is None and status.phase == Phase.LIFT and X_WO is not None:
                w.X_OG_executed = X_WO.inverse().multiply(self._ee_pose.Eval(context)).GetAsMatrix4()
        if status.phase == Phase.DONE and w.done_at is None:
            w.done_at = t
        held_long_enough = w.done_at is not None and t - w.done_at >= self._config.hold_after_lift - 1e-9
        return status.phase == Phase.FAILED or held_long_enough or t - w.started >= self._config.attempt_timeout

    def _judge(self, w: _Watch, status: ServoStatus, t: float) -> AttemptResult:
        if self._body is not None:
            outcome = judge_grasp(w.recorder, X_OG_executed=w.X_OG_executed, X_OG_reference=self._X_OG_reference)
        else:
            outcome = judge_held_by_gripper(w.recorder)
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
