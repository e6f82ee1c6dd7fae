"""hwsim's Gen3: the robot side of lcmt_jaco_command / lcmt_jaco_status.

JacoVelocityDriver integrates the commanded joint velocities into the arm's joint target, as
Kortex's joint speed control moves the arm; a command older than the expiry (by hwsim's clock,
station/hardware/clock.py) means zero velocity, and the target never leads the measured joints
by more than MAX_LEAD (a blocked arm does not wind up). Status: lcmt_jaco_status stamped by that
clock every plant step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from drake import lcmt_jaco_command, lcmt_jaco_status
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from graspdiagram.hwsim.injection import FaultInjection
from graspdiagram.hwsim.joint_station import ARM_POSITION_COMMAND, JointStation
from graspdiagram.station import ports
from graspdiagram.station.hardware.bus import GatedPublisher, add_subscriber
from graspdiagram.station.hardware.clock import Clock
from graspdiagram.station.hardware.gen3 import jaco_status

MAX_LEAD = 0.05  # rad


@dataclass(frozen=True)
class VelocityState:
    target: np.ndarray | None = None
    velocity: np.ndarray | None = None  # the velocity applied over the last period


class JacoVelocityDriver(LeafSystem):
    """command (Python lcmt_jaco_command), arm_state -> the arm's joint target."""

    def __init__(self, period: float, expiry: float, clock: Clock):
        super().__init__()
        self._period, self._expiry, self._clock = period, expiry, clock
        self._command = self.DeclareAbstractInputPort("command", AbstractValue.Make(lcmt_jaco_command()))
        self._arm_state = self.DeclareVectorInputPort(ports.ARM_STATE, 14)
        self._state = self.DeclareAbstractState(AbstractValue.Make(VelocityState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("target", 7, self._calc_target,
                                     prerequisites_of_calc={self.all_state_ticket(), self._arm_state.ticket()})

    def driver_state(self, context) -> VelocityState:
        return context.get_abstract_state(int(self._state)).get_value()

    def commanded_velocity(self, context) -> np.ndarray:
        message = self._command.Eval(context)
        fresh = message.utime != 0 and abs(self._clock.now(context) - message.utime * 1e-6) <= self._expiry
        if not fresh or message.num_joints != 7:
            return np.zeros(7)
        return np.asarray(message.joint_velocity, float)

    def _update(self, context, state):
        old = self.driver_state(context)
        q = np.asarray(self._arm_state.Eval(context)[:7])
        target = old.target if old.target is not None else q.copy()
        v = self.commanded_velocity(context)
        target = q + np.clip(target + v * self._period - q, -MAX_LEAD, MAX_LEAD)
        state.get_mutable_abstract_state(int(self._state)).set_value(VelocityState(target, v))

    def _calc_target(self, context, output: BasicVector):
        target = self.driver_state(context).target
        output.SetFromVector(target if target is not None else self._arm_state.Eval(context)[:7])


class JacoStatusMessage(LeafSystem):
    """arm_state -> lcmt_jaco_status (utime set by the publisher; no fingers: the gripper has
    its own channels)."""

    def __init__(self):
        super().__init__()
        self._arm_state = self.DeclareVectorInputPort(ports.ARM_STATE, 14)
        self.DeclareAbstractOutputPort("lcmt_jaco_status", lambda: AbstractValue.Make(lcmt_jaco_status()), self._calc)

    def _calc(self, context, output):
        x = np.asarray(self._arm_state.Eval(context))
        output.set_value(jaco_status(x[:7], x[7:]))


def add_gen3_robot(builder: DiagramBuilder, lcm, station: JointStation, injection: FaultInjection,
                   command_channel: str, status_channel: str, expiry: float, period: float,
                   clock: Clock) -> JacoVelocityDriver:
    command = add_subscriber(builder, "gen3_command_subscriber", command_channel, lcmt_jaco_command, lcm)
    driver = builder.AddNamedSystem("gen3_velocity_driver", JacoVelocityDriver(period, expiry, clock))
    builder.Connect(command.get_output_port(), driver.GetInputPort("command"))
    builder.Connect(station.GetOutputPort(ports.ARM_STATE), driver.GetInputPort(ports.ARM_STATE))
    builder.Connect(driver.GetOutputPort("target"), station.GetInputPort(ARM_POSITION_COMMAND))
    status = builder.AddNamedSystem("gen3_status", JacoStatusMessage())
    builder.Connect(station.GetOutputPort(ports.ARM_STATE), status.get_input_port())
    publisher = builder.AddNamedSystem("gen3_status_publisher", GatedPublisher(
        status_channel, lcm, period, lcmt_jaco_status(), stamp=clock))
    builder.Connect(status.get_output_port(), publisher.GetInputPort("message"))
    builder.Connect(injection.GetOutputPort("status_active"), publisher.GetInputPort("active"))
    builder.Connect(injection.GetOutputPort("status_delay"), publisher.GetInputPort("stamp_delay"))
    return driver
