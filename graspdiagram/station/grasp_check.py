"""The one judge of a grasp, for every bench and both methods: the requested object lifted at
least 5 cm and held there for at least 1 s, no other object lifted with it or knocked off the
table, and how far the executed grasp is from a reference one (position and angle).

A runner records PickSamples while it simulates (every object's height and the gripper's width,
through the close, the lift and the hold) and judges them afterwards with judge_pick. Where no
object's pose is known (a real arm), the samples' target heights are the gripper's own and
judge_pick(by_gripper=True) asks only that it rose and held with the fingers stopped on
something: the robot's own belief, not a judgement of the world.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

LIFT_THRESHOLD = 0.05  # m the requested object must rise ...
HOLD_DURATION = 1.0  # ... for at least this long (s)
KNOCKED_OFF_DROP = 0.05  # m: another object this far below the table top has fallen off the table
CLOSED_WIDTH = 0.002  # m: fingers this close are shut on nothing
LIFTED_AND_HELD = "lifted and held"  # the verdict of a success judged on the world
HELD_BY_GRIPPER = "held: lifted with the fingers stopped on an object"  # ... judged by the gripper alone


@dataclass(frozen=True)
class GraspOutcome:
    success: bool
    reason: str  # "lifted and held", or why not
    lift_height: float  # the requested object's rise at the last sample (m)
    held_seconds: float  # longest run with it >= LIFT_THRESHOLD up, fingers not shut (s)
    position_error: float | None = None  # executed vs reference grasp, in the object frame (m)
    angle_error: float | None = None  # (rad), modulo the half turn about the approach axis
    picked: str | None = None  # the object that was lifted and held longest (None: nothing)
    others_lifted: tuple[str, ...] = ()  # other objects that rose LIFT_THRESHOLD or more
    knocked_off: tuple[str, ...] = ()  # other objects that fell below the table top

    def as_dict(self) -> dict:
        out = {}
        for k, v in self.__dict__.items():
            if isinstance(v, (float, np.floating)):
                v = float(v)
            elif isinstance(v, tuple):
                v = list(v)
            out[k] = v
        return out


@dataclass
class PickSamples:
    """Samples of a pick: each object's height (m, in W) and the gripper's width over time.
    `rest`: each object's height before the grasp; `target`: the requested one."""

    target: str
    rest: dict[str, float]
    times: list[float] = field(default_factory=list)
    heights: dict[str, list[float]] = field(default_factory=dict)
    widths: list[float] = field(default_factory=list)

    def sample(self, t: float, heights: Mapping[str, float], gripper_width: float) -> None:
        self.times.append(float(t))
        for name in self.rest:
            self.heights.setdefault(name, []).append(float(heights[name]))
        self.widths.append(float(gripper_width))

    def with_sample(self, t: float, heights: Mapping[str, float], gripper_width: float) -> PickSamples:
        """A copy with one more sample (for a system's state, which is replaced, never mutated)."""
        copy = PickSamples(self.target, dict(self.rest), list(self.times),
                           {k: list(v) for k, v in self.heights.items()}, list(self.widths))
        copy.sample(t, heights, gripper_width)
        return copy


def _longest_run(times: np.ndarray, ok: np.ndarray) -> float:
    held, start = 0.0, None
    for ti, good in zip(times, ok):
        if good and start is None:
            start = ti
        if not good:
            start = None
        if start is not None:
            held = max(held, ti - start)
    return held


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


def pinch_error(X_OG_executed: np.ndarray, centre_O: np.ndarray, axis_O: np.ndarray) -> tuple[float, float]:
    """A gripper grasp against a person's pinch, both in O: the distance (m) from G to the pinch
    centre and the angle (rad) between the gripper's closing axis (+Y_G) and the pinch's
    thumb-to-index axis, modulo a half turn (either finger may take either side)."""
    X = np.asarray(X_OG_executed, float)
    axis = np.asarray(axis_O, float)
    norm = float(np.linalg.norm(axis))
    angle = float(np.arccos(np.clip(abs(X[:3, 1] @ axis) / norm, 0.0, 1.0))) if norm > 1e-9 else None
    return float(np.linalg.norm(X[:3, 3] - np.asarray(centre_O, float))), angle


def judge_pick(samples: PickSamples, closed_width: float = CLOSED_WIDTH,
               X_OG_executed: np.ndarray | None = None, X_OG_reference: np.ndarray | None = None,
               by_gripper: bool = False, errors: tuple[float | None, float | None] | None = None,
               table_z: float = 0.0) -> GraspOutcome:
    """The verdict on the samples. `errors` (position, angle) where the caller measured them
    against another reference (a person's pinch); else from X_OG_executed vs X_OG_reference.
    `table_z`: the table top's height (W is on it: 0)."""
    t = np.asarray(samples.times)
    widths = np.asarray(samples.widths)
    rises = {name: np.asarray(samples.heights.get(name, []), float) - z for name, z in samples.rest.items()}
    rise = rises.get(samples.target, np.zeros(0))
    not_shut = widths > closed_width
    held = {name: _longest_run(t, (r >= LIFT_THRESHOLD) & not_shut) if len(r) else 0.0 for name, r in rises.items()}
    others = [n for n in rises if n != samples.target]
    others_lifted = tuple(n for n in others if len(rises[n]) and rises[n].max() >= LIFT_THRESHOLD)
    knocked_off = tuple(n for n in others if samples.heights.get(n) and min(samples.heights[n]) < table_z - KNOCKED_OFF_DROP)
    up = [n for n in rises if held[n] > 0.0]
    picked = max(up, key=lambda n: held[n]) if up else None
    if errors is None:
        errors = (None, None)
        if X_OG_executed is not None and X_OG_reference is not None:
            errors = grasp_error(X_OG_executed, X_OG_reference)
    final_rise = float(rise[-1]) if len(rise) else 0.0
    target_held = held.get(samples.target, 0.0)
    if len(t) == 0:
        reason = "no samples recorded"
    elif widths[-1] <= closed_width and final_rise < LIFT_THRESHOLD:
        reason = "empty grasp: the fingers closed on nothing"
    elif rise.max(initial=0.0) < LIFT_THRESHOLD:
        reason = f"object not lifted (rose {1000 * rise.max(initial=0.0):.0f} mm)"
        if others_lifted:
            reason += f"; lifted {', '.join(others_lifted)} instead"
    elif target_held < HOLD_DURATION - 1e-6:
        reason = f"object slipped (held {target_held:.2f} s)"
    elif others_lifted:
        reason = f"another object was lifted with it: {', '.join(others_lifted)}"
    elif knocked_off:
        reason = f"knocked off the table: {', '.join(knocked_off)}"
    else:
        reason = HELD_BY_GRIPPER if by_gripper else LIFTED_AND_HELD
    success = reason in (HELD_BY_GRIPPER, LIFTED_AND_HELD)
    return GraspOutcome(success, reason, final_rise, target_held, *errors, picked=picked,
                        others_lifted=others_lifted, knocked_off=knocked_off)


def object_heights(poses: Mapping[str, RigidTransform]) -> dict[str, float]:
    return {name: float(X.translation()[2]) for name, X in poses.items()}
