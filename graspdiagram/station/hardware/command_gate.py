"""Joint targets for a real arm: clamped to its limits, frozen while the station holds.

CommandGate turns differential IK's joint positions into the targets sent to the driver:
clipped to the joint position limits, stepped at most at the velocity limit per period, and
kept where they are when the grasp frame would leave the workspace box (a step back toward
the box is allowed). While `holding` it keeps the last target (nothing new is sent on stale
data); before the first status it is inactive and nothing is published at all.

GripperCommandHold latches the gripper command while holding, and HoldableTargetSource is the
simulated station's Cartesian target source whose target snaps to the measured pose while the
gate is resetting, so that after the start or a reset the arm moves on from where it stands.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from graspdiagram.scenario import HardwareLimits
from graspdiagram.station import ports
from graspdiagram.station.cartesian import CartesianTargetSource

log = logging.getLogger("graspdiagram.hardware")


@dataclass(frozen=True)
class JointLimits:
    q_lo: np.ndarray
    q_hi: np.ndarray
    v_max: np.ndarray


def joint_limits(control_plant: MultibodyPlant, limits: HardwareLimits) -> JointLimits:
    """The control plant's 7 arm joints' limits, narrowed by the scenario's margins."""
    joints = [control_plant.get_joint(i) for i in control_plant.GetJointIndices()]
    joints = [j for j in joints if j.num_velocities() == 1]
    q_lo = np.array([j.position_lower_limits()[0] for j in joints]) + limits.joint_margin
    q_hi = np.array([j.position_upper_limits()[0] for j in joints]) - limits.joint_margin
    v_max = np.array([j.velocity_upper_limits()[0] for j in joints]) * limits.joint_velocity_fraction
    return JointLimits(q_lo, q_hi, v_max)


def _outside(p: np.ndarray, box: np.ndarray) -> float:
    """How far p lies outside the box [[x_lo, x_hi], [y_lo, y_hi], [z_lo, z_hi]] (0 inside)."""
    return float(np.linalg.norm(np.maximum(box[:, 0] - p, 0.0) + np.maximum(p - box[:, 1], 0.0)))


@dataclass(frozen=True)
class GateState:
    q: np.ndarray | None = None  # the last target sent; None before the first status
    v: np.ndarray = field(default_factory=lambda: np.zeros(7))  # its rate of change over the last period
    clamped: bool = False  # the last step was cut by a limit
    settling: int = 0  # periods left before the first move (the IK and target restart meanwhile)
    warned_at: float = -1e9  # simulation time of the last clamp warning


CLAMP_WARNING_PERIOD = 1.0  # s between log lines about clamped targets
SETTLING_PERIODS = 2  # after the first status or a hold, the target and IK restart from the arm first


class CommandGate(LeafSystem):
    """q_desired (7), arm_state (14), holding -> q_command, v_command, active, resetting,
    use_robot_state.

    `resetting` (before the first move, while holding and for SETTLING_PERIODS after) tells the
    Cartesian target to sit on the measured pose and the IK to start from the measured joints,
    so that nothing computed from the arm's state before its status arrived ever moves it.
    """

    def __init__(self, control_plant: MultibodyPlant, grasp_frame_name: str, limits: HardwareLimits, period: float):
        super().__init__()
        self._plant = control_plant
        self._plant_context = control_plant.CreateDefaultContext()
        self._G = control_plant.GetFrameByName(grasp_frame_name)
        self._limits = joint_limits(control_plant, limits)
        self._box = np.array([limits.workspace_x, limits.workspace_y, limits.workspace_z], float)
        self._period = period
        self._q_desired = self.DeclareVectorInputPort("q_desired", 7)
        self._arm_state = self.DeclareVectorInputPort(ports.ARM_STATE, 14)
        self._holding = self.DeclareAbstractInputPort("holding", AbstractValue.Make(True))
        self._state = self.DeclareAbstractState(AbstractValue.Make(GateState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("q_command", 7, self._calc_q, prerequisites_of_calc={self.all_state_ticket()})
        self.DeclareVectorOutputPort("v_command", 7, self._calc_v, prerequisites_of_calc={self.all_state_ticket()})
        self.DeclareAbstractOutputPort("active", lambda: AbstractValue.Make(False), self._calc_active,
                                       prerequisites_of_calc={self.all_state_ticket()})
        self.DeclareAbstractOutputPort("resetting", lambda: AbstractValue.Make(True), self._calc_resetting,
                                       prerequisites_of_calc={self.all_state_ticket()})
        self.DeclareAbstractOutputPort("use_robot_state", lambda: AbstractValue.Make(True), self._calc_use_robot_state,
                                       prerequisites_of_calc={self.all_state_ticket()})

    @property
    def limits(self) -> JointLimits:
        return self._limits

    def grasp_position(self, q: np.ndarray) -> np.ndarray:
        self._plant.SetPositions(self._plant_context, q)
        return self._G.CalcPoseInWorld(self._plant_context).translation()

    def _gate(self, context) -> GateState:
        return context.get_abstract_state(int(self._state)).get_value()

    def _step(self, q_prev: np.ndarray, q_desired: np.ndarray) -> tuple[np.ndarray, bool]:
        lim, dt = self._limits, self._period
        q = np.clip(q_desired, lim.q_lo, lim.q_hi)
        q = q_prev + np.clip(q - q_prev, -lim.v_max * dt, lim.v_max * dt)
        clamped = not np.allclose(q, q_desired, atol=1e-9)
        out_before = _outside(self.grasp_position(q_prev), self._box)
        out_after = _outside(self.grasp_position(q), self._box)
        if out_after > 0.0 and out_after >= out_before:
            return q_prev.copy(), True
        return q, clamped

    def _update(self, context, state):
        gate = self._gate(context)
        holding = self._holding.Eval(context)
        if holding:
            new = replace(gate, v=np.zeros(7), clamped=False, settling=SETTLING_PERIODS)
        elif gate.q is None:  # first status: start from where the arm is
            new = GateState(q=np.asarray(self._arm_state.Eval(context)[:7], float).copy(), settling=SETTLING_PERIODS)
        elif gate.settling > 0:
            new = replace(gate, v=np.zeros(7), settling=gate.settling - 1)
        else:
            q, clamped = self._step(gate.q, np.asarray(self._q_desired.Eval(context), float))
            warned_at = gate.warned_at
            if clamped and context.get_time() - warned_at >= CLAMP_WARNING_PERIOD:
                log.warning("joint targets clamped to the joint, velocity or workspace limits")
                warned_at = context.get_time()
            new = GateState(q=q, v=(q - gate.q) / self._period, clamped=clamped, warned_at=warned_at)
        state.get_mutable_abstract_state(int(self._state)).set_value(new)

    def _calc_q(self, context, output: BasicVector):
        gate = self._gate(context)
        output.SetFromVector(gate.q if gate.q is not None else self._arm_state.Eval(context)[:7])

    def _calc_v(self, context, output: BasicVector):
        output.SetFromVector(self._gate(context).v)

    def _calc_active(self, context, output):
        output.set_value(self._gate(context).q is not None)

    def _resetting(self, context) -> bool:
        gate = self._gate(context)
        return gate.q is None or gate.settling > 0 or bool(self._holding.Eval(context))

    def _calc_resetting(self, context, output):
        output.set_value(self._resetting(context))

    def _calc_use_robot_state(self, context, output):
        output.set_value(self._resetting(context) or self._gate(context).clamped)


class GripperCommandHold(LeafSystem):
    """gripper_command [width, force] -> the same, latched at its last value while holding.
    Unconnected: open (max_width) with the default force, as the simulated gripper."""

    def __init__(self, max_width: float, default_force: float, period: float):
        super().__init__()
        self._command = self.DeclareVectorInputPort(ports.GRIPPER_COMMAND, 2)
        self._holding = self.DeclareAbstractInputPort("holding", AbstractValue.Make(True))
        self._default = np.array([max_width, default_force])
        self._latched = self.DeclareDiscreteState(self._default)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("width", 1, lambda c, o: o.SetFromVector(c.get_discrete_state(self._latched).value()[:1]),
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("force", 1, lambda c, o: o.SetFromVector(c.get_discrete_state(self._latched).value()[1:]),
                                     prerequisites_of_calc={self.xd_ticket()})

    def _update(self, context, discrete_state):
        if self._holding.Eval(context):
            return
        command = self._command.Eval(context) if self._command.HasValue(context) else self._default
        width, force = float(command[0]), float(command[1])
        discrete_state.set_value(int(self._latched), [max(0.0, min(width, self._default[0])),
                                                      force if force > 0 else self._default[1]])


class HoldableTargetSource(CartesianTargetSource):
    """CartesianTargetSource plus a `holding` input: while true the target is the measured
    pose, so that a hold ends without a jump and a held arm never winds up a lead."""

    def __init__(self, period: float):
        super().__init__(period)
        self._holding = self.DeclareAbstractInputPort("holding", AbstractValue.Make(True))

    def holding_port(self):
        return self._holding

    def _update(self, context, state):
        if self._holding.Eval(context):
            state.get_mutable_abstract_state(int(self._target)).set_value(self.measured_pose_port().Eval(context))
            return
        super()._update(context, state)
