"""Turns the station's pose, twist and mode commands into one smooth target pose for G."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.systems.framework import LeafSystem

from graspdiagram.station import ports
from graspdiagram.station.ports import EeCommandMode


def _step_toward(X_from: RigidTransform, X_to: RigidTransform, max_dp: float, max_dtheta: float) -> RigidTransform:
    """Moves at most max_dp metres and max_dtheta radians from X_from toward X_to."""
    dp = X_to.translation() - X_from.translation()
    dist = np.linalg.norm(dp)
    p = X_from.translation() + (dp if dist <= max_dp else dp * (max_dp / dist))
    R_delta = X_to.rotation().multiply(X_from.rotation().inverse())
    aa = R_delta.ToAngleAxis()
    angle = aa.angle()
    if angle > max_dtheta:
        R = RotationMatrix(AngleAxis(max_dtheta, aa.axis())).multiply(X_from.rotation())
    else:
        R = X_to.rotation()
    return RigidTransform(R, p)


class CartesianTargetSource(LeafSystem):
    """Holds the target pose of G in state and moves it each `period`.

    POSE mode: the target walks toward ee_pose_command at most `max_speed` (m/s) and
    `max_angular_speed` (rad/s), so large commands give straight, bounded-speed motions.
    TWIST mode: the target integrates ee_twist_command. HOLD: the target stays.
    In every mode the target is kept within `max_lead` metres (and 0.3 rad) of the measured
    pose, so a blocked arm never winds up a large error that would snap it when freed.
    """

    def __init__(
        self,
        period: float,
        max_speed: float = 0.25,
        max_angular_speed: float = 1.0,
        max_lead: float = 0.03,
    ):
        super().__init__()
        self._period = period
        self._max_speed = max_speed
        self._max_angular_speed = max_angular_speed
        self._max_lead = max_lead
        self._pose_cmd = self.DeclareAbstractInputPort(
            ports.EE_POSE_COMMAND, AbstractValue.Make(RigidTransform())
        )
        self._twist_cmd = self.DeclareVectorInputPort(ports.EE_TWIST_COMMAND, 6)
        self._mode = self.DeclareAbstractInputPort(
            ports.EE_COMMAND_MODE, AbstractValue.Make(EeCommandMode.HOLD)
        )
        self._measured = self.DeclareAbstractInputPort(
            "ee_pose_measured", AbstractValue.Make(RigidTransform())
        )
        self._target = self.DeclareAbstractState(AbstractValue.Make(RigidTransform()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("X_WG_target", self._target)

    def pose_command_port(self):
        return self._pose_cmd

    def twist_command_port(self):
        return self._twist_cmd

    def mode_port(self):
        return self._mode

    def measured_pose_port(self):
        return self._measured

    def active_mode(self, context) -> EeCommandMode:
        if self._mode.HasValue(context):
            return EeCommandMode(self._mode.Eval(context))
        if self._pose_cmd.HasValue(context):
            return EeCommandMode.POSE
        if self._twist_cmd.HasValue(context):
            return EeCommandMode.TWIST
        return EeCommandMode.HOLD

    def _initialize(self, context, state):
        state.get_mutable_abstract_state(int(self._target)).set_value(self._measured.Eval(context))

    def _update(self, context, state):
        X_target = context.get_abstract_state(int(self._target)).get_value()
        X_meas = self._measured.Eval(context)
        mode = self.active_mode(context)
        dt = self._period
        if mode == EeCommandMode.POSE:
            X_target = _step_toward(
                X_target, self._pose_cmd.Eval(context), self._max_speed * dt, self._max_angular_speed * dt
            )
        elif mode == EeCommandMode.TWIST:
            V = np.asarray(self._twist_cmd.Eval(context), float)
            w, v = V[:3], V[3:]
            speed = np.linalg.norm(v)
            if speed > self._max_speed:
                v = v * (self._max_speed / speed)
            w_norm = np.linalg.norm(w)
            R = X_target.rotation()
            if w_norm > 1e-12:
                step = min(w_norm, self._max_angular_speed) * dt
                R = RotationMatrix(AngleAxis(step, w / w_norm)).multiply(R)
            X_target = RigidTransform(R, X_target.translation() + v * dt)
        # Anti wind-up: never lead the measured pose by more than max_lead / 0.3 rad.
        X_target = _step_toward(X_meas, X_target, self._max_lead, 0.3)
        state.get_mutable_abstract_state(int(self._target)).set_value(X_target)
