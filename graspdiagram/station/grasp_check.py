"""Did a grasp work? Lifted at least 5 cm and held for 1 s, and how far from a reference grasp.

Benchmarks record samples while they simulate (GraspRecorder) and judge them afterwards
(judge_grasp), so the same check serves every arm and method.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

LIFT_THRESHOLD = 0.05  # m
HOLD_DURATION = 1.0  # s


@dataclass
class GraspOutcome:
    success: bool
    reason: str  # "lifted and held", or why not
    lift_height: float  # object's rise at the end (m)
    held_seconds: float  # longest run with the object >= LIFT_THRESHOLD up (s)
    position_error: float | None = None  # executed vs reference grasp, in O (m)
    angle_error: float | None = None  # (rad), modulo the half turn about the approach axis

    def as_dict(self) -> dict:
        return {k: (None if v is None else (float(v) if isinstance(v, (float, np.floating)) else v))
                for k, v in self.__dict__.items()}


@dataclass
class GraspRecorder:
    """Samples of (time, object pose in W, gripper width) during and after a lift."""

    z_rest: float  # object's height before the grasp
    times: list[float] = field(default_factory=list)
    heights: list[float] = field(default_factory=list)
    widths: list[float] = field(default_factory=list)

    def sample(self, t: float, X_WO: RigidTransform, gripper_width: float) -> None:
        self.times.append(t)
        self.heights.append(float(X_WO.translation()[2]))
        self.widths.append(float(gripper_width))


def grasp_error(X_OG_executed: np.ndarray, X_OG_reference: np.ndarray) -> tuple[float, float]:
    """Position (m) and angle (rad) between two grasps in O; a parallel grasp equals itself
    turned half a turn about its approach axis."""
    A, B = np.asarray(X_OG_executed), np.asarray(X_OG_reference)
    dp = float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
    best = np.inf
    for flip in (np.eye(3), RotationMatrix.MakeZRotation(np.pi).matrix()):
        R = A[:3, :3].T @ B[:3, :3] @ flip
        best = min(best, float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))
    return dp, best


def judge_grasp(
    recorder: GraspRecorder,
    closed_width: float = 0.002,
    X_OG_executed: np.ndarray | None = None,
    X_OG_reference: np.ndarray | None = None,
) -> GraspOutcome:
    """Success: the object rose >= 5 cm and stayed up for >= 1 s, fingers not fully shut."""
    t = np.asarray(recorder.times)
    rise = np.asarray(recorder.heights) - recorder.z_rest
    widths = np.asarray(recorder.widths)
    up = (rise >= LIFT_THRESHOLD) & (widths > closed_width)
    held = 0.0
    start = None
    for ti, ok in zip(t, up):
        if ok and start is None:
            start = ti
        if not ok:
            start = None
        if start is not None:
            held = max(held, ti - start)
    errors = (None, None)
    if X_OG_executed is not None and X_OG_reference is not None:
        errors = grasp_error(X_OG_executed, X_OG_reference)
    final_rise = float(rise[-1]) if len(rise) else 0.0
    if len(t) == 0:
        reason = "no samples recorded"
    elif widths[-1] <= closed_width and final_rise < LIFT_THRESHOLD:
        reason = "empty grasp: the fingers closed on nothing"
    elif rise.max(initial=0.0) < LIFT_THRESHOLD:
        reason = f"object not lifted (rose {1000 * rise.max(initial=0.0):.0f} mm)"
    elif held < HOLD_DURATION - 1e-6:
        reason = f"object slipped (held {held:.2f} s)"
    else:
        reason = "lifted and held"
    return GraspOutcome(reason == "lifted and held", reason, final_rise, held, *errors)


def judge_held_by_gripper(recorder: GraspRecorder, closed_width: float = 0.002) -> GraspOutcome:
    """Where the object's pose is unknown (a real arm): the recorder's heights are the gripper's.
    Success: it rose >= 5 cm and held >= 1 s with the fingers stopped on something, not shut."""
    outcome = judge_grasp(recorder, closed_width)
    if outcome.success:
        return replace(outcome, reason="held: lifted with the fingers stopped on an object")
    if recorder.widths and recorder.widths[-1] <= closed_width:
        return replace(outcome, reason="empty grasp: the fingers closed on nothing")
    return outcome
