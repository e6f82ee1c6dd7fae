"""Timed end-effector waypoints: scripted motions for demonstrations, tests and benchmarks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from graspdiagram.station import ports


@dataclass
class Waypoint:
    """Hold `X_WG` (grasp frame G in W) and the gripper command for `duration` seconds."""

    duration: float
    X_WG: RigidTransform
    gripper_width: float
    gripper_force: float = 40.0
    label: str = ""


def waypoint_at(waypoints: list[Waypoint], elapsed: float) -> Waypoint:
    """The waypoint held `elapsed` seconds after the first began (the last one after the end)."""
    ends = np.cumsum([w.duration for w in waypoints])
    return waypoints[min(int(np.searchsorted(ends, elapsed, side="right")), len(waypoints) - 1)]


def segment_end(waypoints: list[Waypoint], label: str) -> float:
    """Seconds from the first waypoint's start to the end of the first one labelled `label`."""
    end = 0.0
    for w in waypoints:
        end += w.duration
        if w.label == label:
            return end
    raise KeyError(label)


class WaypointPlayer(LeafSystem):
    """Plays waypoints from `start_time`: outputs ee_pose_command and gripper_command.

    The station's Cartesian target source limits the speed between waypoints, so a waypoint
    only needs a duration long enough for the motion to finish. After the last waypoint the
    player holds it.
    """

    def __init__(self, waypoints: list[Waypoint], start_time: float = 0.0):
        super().__init__()
        if not waypoints:
            raise ValueError("WaypointPlayer needs at least one waypoint")
        self._waypoints = list(waypoints)
        self._start = start_time
        self.DeclareAbstractOutputPort(
            ports.EE_POSE_COMMAND, lambda: AbstractValue.Make(RigidTransform()), self._calc_pose
        )
        self.DeclareVectorOutputPort(ports.GRIPPER_COMMAND, 2, self._calc_gripper)

    def active(self, t: float) -> Waypoint:
        return waypoint_at(self._waypoints, t - self._start)

    def end_time(self) -> float:
        return self._start + sum(w.duration for w in self._waypoints)

    def segment_end(self, label: str) -> float:
        """End time of the first waypoint with this label."""
        return self._start + segment_end(self._waypoints, label)

    def _calc_pose(self, context, output):
        output.set_value(self.active(context.get_time()).X_WG)

    def _calc_gripper(self, context, output: BasicVector):
        w = self.active(context.get_time())
        output.SetFromVector([w.gripper_width, w.gripper_force])


def offset_along_world_z(X_WG: RigidTransform, dz: float) -> RigidTransform:
    return RigidTransform(X_WG.rotation(), X_WG.translation() + [0.0, 0.0, dz])


def pick_waypoints(
    X_WG_start: RigidTransform,
    X_WG_grasp: RigidTransform,
    open_width: float,
    force: float = 40.0,
    approach: float = 0.10,
    lift: float = 0.10,
    hold: float = 1.0,
    speed: float = 0.2,
) -> list[Waypoint]:
    """Start -> above the grasp -> down -> close -> lift -> hold, with durations from `speed`."""
    above = offset_along_world_z(X_WG_grasp, approach)
    lifted = offset_along_world_z(X_WG_grasp, lift)

    def travel(a: RigidTransform, b: RigidTransform) -> float:
        d = np.linalg.norm(a.translation() - b.translation())
        angle = a.rotation().multiply(b.rotation().inverse()).ToAngleAxis().angle()
        return 0.3 + max(d / speed, angle / 1.0) * 1.3

    return [
        Waypoint(travel(X_WG_start, above), above, open_width, force, "above"),
        Waypoint(travel(above, X_WG_grasp) + 0.3, X_WG_grasp, open_width, force, "descend"),
        Waypoint(1.2, X_WG_grasp, 0.0, force, "close"),
        Waypoint(travel(X_WG_grasp, lifted), lifted, 0.0, force, "lift"),
        Waypoint(hold, lifted, 0.0, force, "hold"),
    ]


def nearest_grasp_flip(X_WG: RigidTransform, X_WG_reference: RigidTransform) -> RigidTransform:
    """X_WG or X_WG turned half a turn about its approach axis, whichever is nearer in
    orientation to X_WG_reference (a parallel gripper grasps the same both ways)."""
    flipped = RigidTransform(X_WG.rotation().multiply(RotationMatrix.MakeZRotation(np.pi)), X_WG.translation())

    def angle(X):
        return X.rotation().multiply(X_WG_reference.rotation().inverse()).ToAngleAxis().angle()

    return X_WG if angle(X_WG) <= angle(flipped) else flipped
