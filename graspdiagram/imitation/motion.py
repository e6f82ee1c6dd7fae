"""The motion system: the task supervisor's MotionCommand becomes the station's end-effector
pose and gripper commands, and a MotionStatus comes back (seed 000, Fig. 1: "motion").

    HOLD     keep the pose measured when the command arrived, the gripper as it was; done at once
    OBSERVE  the observe pose: the wrist camera looking straight down on the workspace centre
    SCAN i   scan pose i (1..N) of the config: the camera looking down on one part of the workspace
    GRASP    pre-grasp (the plan's approach pose, the gripper open to the plan's approach width)
             -> grasp pose -> close all the way with a force limit -> lift -> hold; done and ok when lifted and held with the
             gripper stopped short of its commanded width (an object between the fingers), done
             and not ok with the reason otherwise (a pose not reached in time, closed on nothing,
             dropped, no plan)
    RELEASE  after a grasp that lifted: back down by the lift (or until what it holds rests on
             something), open, rise by the lift; after any other command: open where it is, rise

A pose counts as reached when the measured grasp frame G stays within a position and angle
tolerance of the commanded one for `settle_s`. The whole machine lives in one abstract state (a
MotionState, replaced, never mutated), advanced by a periodic unrestricted update; outputs only
read it.

Inputs: `motion_command` (MotionCommand; a new `sequence` is a new command), `ee_pose`
(RigidTransform, measured G in W), `gripper_state` ([width, width rate, force]).
Outputs: `ee_pose_command` (RigidTransform), `gripper_command` ([width, force]), `motion_status`
(MotionStatus). The station's `ee_command_mode` stays unconnected: a connected pose command
drives the arm (station/ports.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from graspdiagram.control.waypoints import nearest_grasp_flip, offset_along_world_z
from graspdiagram.imitation.messages import Motion, MotionCommand, MotionStatus
from graspdiagram.scenario import Scenario, Workspace
from graspdiagram.station import ports
from graspdiagram.station.arms import arm_spec
from graspdiagram.station.sim_station import camera_in_grasp_frame


def _centre(ws: Workspace) -> tuple[float, float]:
    return 0.5 * (ws.x[0] + ws.x[1]), 0.5 * (ws.y[0] + ws.y[1])


def _quadrant_centres(ws: Workspace) -> tuple[tuple[float, float], ...]:
    """The centres of the workspace's four quarters, near side first."""
    xs = [ws.x[0] + f * (ws.x[1] - ws.x[0]) for f in (0.25, 0.75)]
    ys = [ws.y[0] + f * (ws.y[1] - ws.y[0]) for f in (0.75, 0.25)]
    return tuple((x, y) for x in xs for y in ys)


NO_COMMAND = MotionCommand().sequence  # the supervisor's command before its first one
_DEFAULT_WORKSPACE = Workspace()  # the default scenario's placement.workspace


@dataclass(frozen=True)
class MotionConfig:
    period_s: float = 0.02  # how often the machine steps
    # Where the wrist camera looks from: straight down on a point of the table, from a height
    # (m above the table top). Both arms reach these comfortably (G stays within 0.6 m of the base).
    observe_xy: tuple[float, float] = _centre(_DEFAULT_WORKSPACE)
    observe_height: float = 0.45  # the camera sees about 0.46 x 0.35 m of table from here
    scan_xy: tuple[tuple[float, float], ...] = _quadrant_centres(_DEFAULT_WORKSPACE)
    scan_height: float = 0.35  # closer than the observe pose: each quarter seen larger
    view_yaw_deg: float = 0.0  # G's turn about the vertical at the views (0: as at home, +X_G along +X_W)
    # Reaching a pose.
    position_tolerance: float = 0.01  # m
    angle_tolerance: float = 0.05  # rad
    settle_s: float = 0.15  # within tolerance this long: reached
    # ... and at a view or the grasp pose also still: the measured pose within still_m and
    # still_rad of where it was still_s ago. A wrist camera's frame is read up to 0.2 s after it
    # was taken (hwsim: a 10 Hz camera, its render and the bus) and is paired with the pose
    # measured when it is read; fingers closing on a still arm close where the plan says.
    still_s: float = 0.3
    still_m: float = 0.002
    still_rad: float = 0.005
    still_phases: tuple[str, ...] = ("observe", "scan", "descend")  # "scan": every scan pose
    move_timeout_s: float = 10.0  # one pose not reached within this: done, not ok
    # The grasp.
    open_width: float | None = None  # approach with the gripper this wide (None: the arm's widest)
    # Close all the way, force-limited, as a parallel gripper grasps: the fingers stop on the
    # object wherever it is, so neither the taught width's margin nor a width measured from
    # depth (a top view misjudges the width where the pads are) can stop them short of it.
    close_width: float = 0.0
    force: float = 40.0  # N
    close_min_s: float = 0.4  # closing takes at least this long ...
    close_max_s: float = 2.5  # ... and at most this long (fingers still moving: go on anyway)
    # Stopped (slower than `still_rate`, m/s) within `empty_margin` (m) of the commanded width:
    # nothing in between (the thinnest shipped object, a screw, is 4 mm across).
    still_rate: float = 0.003
    empty_margin: float = 0.003
    lift: float = 0.10  # m, straight up from the grasp pose
    hold_s: float = 1.0  # holding the lifted object this long before done
    open_s: float = 0.6  # RELEASE: the gripper opens this long before rising
    lower_s: float = 3.0  # RELEASE: lowering stopped short this long (on something): open there

    @classmethod
    def over(cls, workspace: Workspace, **overrides) -> MotionConfig:
        """The views for another workspace: observe its centre, scan its four quarters."""
        return cls(**{"observe_xy": _centre(workspace), "scan_xy": _quadrant_centres(workspace), **overrides})


@dataclass(frozen=True)
class MotionState:
    sequence: int = -1  # the command being carried out
    kind: Motion = Motion.HOLD
    phase: str = ""
    target: RigidTransform = field(default_factory=RigidTransform)  # the pose command
    gripper: tuple[float, float] = (0.0, 0.0)  # the gripper command [width, force]
    phase_start: float = 0.0
    reached_since: float | None = None  # when the measured pose came within tolerance
    still_at: RigidTransform | None = None  # the measured pose the arm has stayed near ...
    still_since: float = 0.0  # ... since then
    goals: tuple[tuple[str, RigidTransform], ...] = ()  # GRASP: (phase, pose) still ahead
    close_width: float = 0.0  # GRASP: the commanded closing width
    status: MotionStatus = MotionStatus()


def look_down_pose(xy, height: float, X_GC: RigidTransform, yaw_deg: float = 0.0) -> RigidTransform:
    """G such that the camera C (X_GC, fixed on the gripper) is `height` above the table point
    `xy` with its optical axis +Z_C pointing straight down, G turned `yaw_deg` about the vertical
    from the arms' home orientation (+Z_G down, +X_G along +X_W)."""
    R_WG0 = RotationMatrix.MakeZRotation(np.deg2rad(yaw_deg)).multiply(RotationMatrix.MakeXRotation(np.pi))
    z_C = R_WG0.multiply(X_GC.rotation()).col(2)
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(z_C, down)
    s, c = float(np.linalg.norm(axis)), float(z_C @ down)
    R_fix = RotationMatrix()  # the shortest turn taking +Z_C onto the downward vertical
    if s > 1e-12:
        k = axis / s
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        R_fix = RotationMatrix(np.eye(3) + s * K + (1 - c) * K @ K)
    R_WG = R_fix.multiply(R_WG0)
    p_WC = np.array([xy[0], xy[1], height])
    return RigidTransform(R_WG, p_WC - R_WG.matrix() @ X_GC.translation())


class MotionSystem(LeafSystem):
    """See the module docstring. X_GC: the wrist camera in the grasp frame (for the views);
    max_width: the gripper's widest opening (m)."""

    def __init__(self, X_GC: RigidTransform, max_width: float, config: MotionConfig | None = None):
        super().__init__()
        self.config = cfg = config or MotionConfig()
        self.max_width = max_width
        self.open_width = min(cfg.open_width or max_width, max_width)
        self.observe_pose = look_down_pose(cfg.observe_xy, cfg.observe_height, X_GC, cfg.view_yaw_deg)
        self.scan_poses = tuple(look_down_pose(xy, cfg.scan_height, X_GC, cfg.view_yaw_deg) for xy in cfg.scan_xy)
        self._command = self.DeclareAbstractInputPort("motion_command", AbstractValue.Make(MotionCommand()))
        self._ee_pose = self.DeclareAbstractInputPort(ports.EE_POSE, AbstractValue.Make(RigidTransform()))
        self._gripper_state = self.DeclareVectorInputPort(ports.GRIPPER_STATE, 3)
        self._state = self.DeclareAbstractState(AbstractValue.Make(MotionState()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(cfg.period_s, 0.0, self._update)
        held = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort(ports.EE_POSE_COMMAND, lambda: AbstractValue.Make(RigidTransform()),
                                       self._calc_pose, held)
        self.DeclareVectorOutputPort(ports.GRIPPER_COMMAND, 2, self._calc_gripper, held)
        self.DeclareAbstractOutputPort("motion_status", lambda: AbstractValue.Make(MotionStatus()),
                                       self._calc_status, held)

    def state(self, context) -> MotionState:
        return context.get_abstract_state(self._state).get_value()

    def _calc_pose(self, context, value):
        value.set_value(self.state(context).target)

    def _calc_gripper(self, context, output: BasicVector):
        output.SetFromVector(self.state(context).gripper)

    def _calc_status(self, context, value):
        value.set_value(self.state(context).status)

    # -- the update -------------------------------------------------------------------------

    def _initialize(self, context, drake_state):
        """Hold where the arm starts, the gripper open."""
        s = MotionState(target=self._ee_pose.Eval(context), gripper=(self.open_width, self.config.force),
                        phase_start=context.get_time())
        drake_state.get_mutable_abstract_state(self._state).set_value(s)

    def _update(self, context, drake_state):
        t = context.get_time()
        s = self.state(context)
        command: MotionCommand = self._command.Eval(context)
        X_meas: RigidTransform = self._ee_pose.Eval(context)
        width, rate, _ = self._gripper_state.Eval(context)
        if command.sequence != s.sequence:
            s = self._start(command, X_meas, t, s)
        elif command.sequence == NO_COMMAND:
            # Nothing asked yet: hold where the arm is now. On hardware the first status may come
            # after initialization, and a pose taken before it is not where the arm is.
            s = replace(s, target=X_meas)
        elif not s.status.done:
            s = self._advance(s, X_meas, float(width), float(rate), t)
        drake_state.get_mutable_abstract_state(self._state).set_value(s)

    def _start(self, command: MotionCommand, X_meas: RigidTransform, t: float, s: MotionState) -> MotionState:
        base = MotionState(command.sequence, command.kind, target=s.target, gripper=s.gripper, phase_start=t)
        if command.kind is Motion.HOLD:
            return replace(base, phase="hold", target=X_meas, status=MotionStatus(command.sequence, True, True, "hold"))
        if command.kind is Motion.OBSERVE:
            return self._go(base, "observe", self.observe_pose, t)
        if command.kind is Motion.SCAN:
            i = command.scan_index
            if not 1 <= i <= len(self.scan_poses):
                return self._fail(base, f"no scan pose {i}: the config has scan poses 1..{len(self.scan_poses)}")
            return self._go(base, f"scan {i}", self.scan_poses[i - 1], t)
        if command.kind is Motion.RELEASE:
            return self._release(base, s, X_meas, t)
        plan = command.plan
        if plan is None or not plan.ok or plan.X_WG is None or plan.X_WPregrasp is None:
            why = plan.reason if plan is not None and plan.reason else "the grasp command carries no usable plan"
            return self._fail(base, why)
        X_WG = RigidTransform(np.asarray(plan.X_WG, float))
        flipped = nearest_grasp_flip(X_WG, X_meas)
        turn = X_WG.inverse().multiply(flipped)  # identity or the half turn about Z_G
        X_WPre = RigidTransform(np.asarray(plan.X_WPregrasp, float)).multiply(turn)
        goals = (("descend", flipped), ("close", flipped), ("lift", offset_along_world_z(flipped, self.config.lift)),
                 ("hold", offset_along_world_z(flipped, self.config.lift)))
        close_width = self.config.close_width
        opening = min(plan.approach_width, self.open_width) if plan.approach_width > 0 else self.open_width
        base = replace(base, gripper=(opening, self.config.force), close_width=close_width)
        return replace(self._go(base, "approach", X_WPre, t), goals=goals)

    def _release(self, base: MotionState, previous: MotionState, X_meas: RigidTransform, t: float) -> MotionState:
        lifted = previous.kind is Motion.GRASP and previous.phase == "hold"
        lift = self.config.lift
        X_down = offset_along_world_z(X_meas, -lift) if lifted else X_meas
        goals = (("open", X_down), ("rise", offset_along_world_z(X_down, lift)))
        return replace(self._go(base, "lower", X_down, t), goals=goals)

    def _go(self, s: MotionState, phase: str, target: RigidTransform, t: float) -> MotionState:
        return replace(s, phase=phase, target=target, phase_start=t, reached_since=None, still_at=None,
                       status=MotionStatus(s.sequence, False, True, phase))

    def _fail(self, s: MotionState, reason: str) -> MotionState:
        return replace(s, status=MotionStatus(s.sequence, True, False, s.phase, reason))

    def _reached(self, s: MotionState, X_meas: RigidTransform, t: float) -> tuple[MotionState, bool]:
        cfg = self.config
        if s.still_at is None or _apart(X_meas, s.still_at, cfg.still_m, cfg.still_rad):
            s = replace(s, still_at=X_meas, still_since=t)
        if _apart(X_meas, s.target, cfg.position_tolerance, cfg.angle_tolerance):
            return replace(s, reached_since=None), False
        since = t if s.reached_since is None else s.reached_since
        needs_still = s.phase.split(" ")[0] in cfg.still_phases
        still = not needs_still or t - s.still_since + 1e-9 >= cfg.still_s
        return replace(s, reached_since=since), still and t - since + 1e-9 >= cfg.settle_s

    def _advance(self, s: MotionState, X_meas: RigidTransform, width: float, rate: float, t: float) -> MotionState:
        cfg = self.config
        elapsed = t - s.phase_start
        if s.phase == "close":
            if elapsed + 1e-9 < cfg.close_min_s or (abs(rate) > cfg.still_rate and elapsed < cfg.close_max_s):
                return s
            if width <= s.close_width + cfg.empty_margin:
                return self._fail(s, f"the gripper closed on nothing (width {1000 * width:.1f} mm, "
                                     f"commanded {1000 * s.close_width:.1f} mm)")
            return self._next_goal(s, t)
        if s.phase == "open":
            return s if elapsed + 1e-9 < cfg.open_s else self._next_goal(s, t)
        if s.phase == "hold":
            if width <= s.close_width + cfg.empty_margin:
                return self._fail(s, f"the object slipped out while holding (width {1000 * width:.1f} mm)")
            if elapsed + 1e-9 < cfg.hold_s:
                return s
            return replace(s, status=MotionStatus(s.sequence, True, True, "hold"))
        s, reached = self._reached(s, X_meas, t)
        if not reached and s.kind is Motion.RELEASE and s.phase == "lower" and elapsed > cfg.lower_s:
            return self._next_goal(s, t)  # what it holds rests on something: let go there
        if not reached:
            if elapsed > cfg.move_timeout_s:
                where = np.round(s.target.translation(), 3).tolist()
                return self._fail(s, f"{s.phase}: the arm did not reach {where} within {cfg.move_timeout_s:.0f} s")
            return s
        if s.kind is Motion.GRASP:
            if s.phase == "lift" and width <= s.close_width + cfg.empty_margin:
                return self._fail(s, f"the object was dropped on the way up (width {1000 * width:.1f} mm)")
            return self._next_goal(s, t)
        if s.goals:
            return self._next_goal(s, t)
        return replace(s, status=MotionStatus(s.sequence, True, True, s.phase))

    def _next_goal(self, s: MotionState, t: float) -> MotionState:
        (phase, target), rest = s.goals[0], s.goals[1:]
        s = self._go(replace(s, goals=rest), phase, target, t)
        if phase == "close":
            s = replace(s, gripper=(s.close_width, self.config.force))
        elif phase == "open":
            s = replace(s, gripper=(self.open_width, self.config.force))
        return s


def _apart(X: RigidTransform, Y: RigidTransform, metres: float, radians: float) -> bool:
    angle = X.rotation().multiply(Y.rotation().inverse()).ToAngleAxis().angle()
    return float(np.linalg.norm(X.translation() - Y.translation())) > metres or angle > radians


def motion_system_for(scenario: Scenario, config: MotionConfig | None = None,
                      X_GC: RigidTransform | None = None) -> MotionSystem:
    """The motion system for the scenario's arm and wrist camera mounting (X_GC: the station's,
    e.g. a hardware station's calibrated mount; default the scenario's model); without a config,
    the views cover the scenario's placement workspace."""
    config = config or MotionConfig.over(scenario.placement.workspace)
    X_GC = X_GC if X_GC is not None else camera_in_grasp_frame(scenario)
    return MotionSystem(X_GC, arm_spec(scenario.arm).max_width, config)
