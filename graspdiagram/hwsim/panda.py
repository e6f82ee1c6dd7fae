"""hwsim's Panda: the robot side of drake-franka-driver in position mode.

Commands arrive through Drake's PandaCommandReceiver; PandaDriverRules applies the driver's
rules before they reach the simulated arm: a command older than the expiry (by hwsim's clock,
the wall clock as the driver's, station/hardware/clock.py) leaves the target at the last
accepted one, and a command for another control mode stops the driver (drake-franka-driver
throws, ends its control loop and publishes no more status). Status goes out as
lcmt_panda_status stamped by that clock at every plant step (Drake's PandaStatusSender stamps
the bare simulation time, which the station would read as stale).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from drake import lcmt_panda_command, lcmt_panda_status
from pydrake.common.value import AbstractValue
from pydrake.manipulation import PandaCommandReceiver, PandaControlMode
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from graspdiagram.hwsim.injection import FaultInjection, Injection
from graspdiagram.hwsim.joint_station import ARM_POSITION_COMMAND, JointStation
from graspdiagram.station import ports
from graspdiagram.station.hardware.bus import GatedPublisher, add_subscriber
from graspdiagram.station.hardware.clock import Clock

log = logging.getLogger("graspdiagram.hwsim")

POSITION_MODE = lcmt_panda_status.CONTROL_MODE_POSITION


@dataclass(frozen=True)
class DriverState:
    target: np.ndarray | None = None  # the joint target the arm tracks (None: not started)
    last_utime: int = 0  # the last command accepted
    stopped: str = ""  # why the driver stopped ("" while it runs)


class PandaDriverRules(LeafSystem):
    """command (Python message), position (the receiver's), arm_state -> the arm's joint target;
    `running` says whether the driver still runs (publishes status)."""

    def __init__(self, period: float, expiry: float, clock: Clock):
        super().__init__()
        self._expiry, self._clock = expiry, clock
        self._command = self.DeclareAbstractInputPort("command", AbstractValue.Make(lcmt_panda_command()))
        self._position = self.DeclareVectorInputPort("position", 7)
        self._arm_state = self.DeclareVectorInputPort(ports.ARM_STATE, 14)
        self._state = self.DeclareAbstractState(AbstractValue.Make(DriverState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        tickets = {self.all_state_ticket(), self._arm_state.ticket()}
        self.DeclareVectorOutputPort("target", 7, self._calc_target, prerequisites_of_calc=tickets)
        self.DeclareAbstractOutputPort("running", lambda: AbstractValue.Make(True),
                                       lambda c, o: o.set_value(not self.driver_state(c).stopped),
                                       prerequisites_of_calc={self.all_state_ticket()})

    def driver_state(self, context) -> DriverState:
        return context.get_abstract_state(int(self._state)).get_value()

    def _update(self, context, state):
        old = self.driver_state(context)
        if old.stopped:
            return
        target = old.target if old.target is not None else np.asarray(self._arm_state.Eval(context)[:7]).copy()
        new = DriverState(target=target, last_utime=old.last_utime)
        message = self._command.Eval(context)
        if message.utime != 0 and message.utime != old.last_utime:
            if message.control_mode_expected != POSITION_MODE or message.num_joint_position != 7:
                reason = (f"command for control mode {message.control_mode_expected} with "
                          f"{message.num_joint_position} positions; this driver runs position mode")
                log.error("hwsim panda driver stopped: %s", reason)
                new = DriverState(target=target, last_utime=message.utime, stopped=reason)
            elif abs(self._clock.now(context) - message.utime * 1e-6) <= self._expiry:
                new = DriverState(target=np.asarray(self._position.Eval(context)).copy(), last_utime=message.utime)
        state.get_mutable_abstract_state(int(self._state)).set_value(new)

    def _calc_target(self, context, output: BasicVector):
        target = self.driver_state(context).target
        output.SetFromVector(target if target is not None else self._arm_state.Eval(context)[:7])


class PandaStatusMessage(LeafSystem):
    """arm_state, the target, the injected faults -> lcmt_panda_status (utime set by the publisher)."""

    def __init__(self):
        super().__init__()
        self._arm_state = self.DeclareVectorInputPort(ports.ARM_STATE, 14)
        self._target = self.DeclareVectorInputPort("position_commanded", 7)
        self._injection = self.DeclareAbstractInputPort("injection", AbstractValue.Make(Injection()))
        self.DeclareAbstractOutputPort("lcmt_panda_status", lambda: AbstractValue.Make(lcmt_panda_status()), self._calc)

    def _calc(self, context, output):
        x = np.asarray(self._arm_state.Eval(context))
        injection = self._injection.Eval(context)
        zeros = [0.0] * 7
        message = lcmt_panda_status()
        message.num_joints = 7
        message.joint_position = x[:7].tolist()
        message.joint_position_desired = np.asarray(self._target.Eval(context)).tolist()
        message.joint_velocity = x[7:].tolist()
        message.joint_velocity_desired = zeros
        message.joint_acceleration_desired = zeros
        message.joint_torque = zeros
        message.joint_torque_desired = zeros
        message.joint_torque_external = zeros
        message.control_command_success_rate = 1.0
        message.robot_mode = lcmt_panda_status.kMove if injection.robot_mode is None else injection.robot_mode
        message.control_mode = POSITION_MODE if injection.control_mode is None else injection.control_mode
        message.robot_utime = int(context.get_time() * 1e6)
        output.set_value(message)


def add_panda_robot(builder: DiagramBuilder, lcm, station: JointStation, injection: FaultInjection,
                    command_channel: str, status_channel: str, expiry: float, period: float,
                    clock: Clock) -> PandaDriverRules:
    cpp_command = add_subscriber(builder, "panda_command_subscriber", command_channel, lcmt_panda_command, lcm, cpp=True)
    receiver = builder.AddNamedSystem("panda_command_receiver", PandaCommandReceiver(7, PandaControlMode.kPosition))
    builder.Connect(cpp_command.get_output_port(), receiver.GetInputPort("lcmt_panda_command"))
    py_command = add_subscriber(builder, "panda_command_watch", command_channel, lcmt_panda_command, lcm)
    rules = builder.AddNamedSystem("panda_driver_rules", PandaDriverRules(period, expiry, clock))
    builder.Connect(py_command.get_output_port(), rules.GetInputPort("command"))
    builder.Connect(receiver.GetOutputPort("position"), rules.GetInputPort("position"))
    split = builder.AddNamedSystem("panda_arm_state_split", Demultiplexer([7, 7]))
    builder.Connect(station.GetOutputPort(ports.ARM_STATE), split.get_input_port())
    builder.Connect(split.get_output_port(0), receiver.GetInputPort("position_measured"))
    builder.Connect(station.GetOutputPort(ports.ARM_STATE), rules.GetInputPort(ports.ARM_STATE))
    builder.Connect(rules.GetOutputPort("target"), station.GetInputPort(ARM_POSITION_COMMAND))
    status = builder.AddNamedSystem("panda_status", PandaStatusMessage())
    builder.Connect(station.GetOutputPort(ports.ARM_STATE), status.GetInputPort(ports.ARM_STATE))
    builder.Connect(rules.GetOutputPort("target"), status.GetInputPort("position_commanded"))
    builder.Connect(injection.GetOutputPort("injection"), status.GetInputPort("injection"))
    publisher = builder.AddNamedSystem("panda_status_publisher", GatedPublisher(
        status_channel, lcm, period, lcmt_panda_status(), stamp=clock))
    builder.Connect(status.get_output_port(), publisher.GetInputPort("message"))
    builder.Connect(rules.GetOutputPort("running"), injection.GetInputPort("driver_running"))
    builder.Connect(injection.GetOutputPort("status_active"), publisher.GetInputPort("active"))
    builder.Connect(injection.GetOutputPort("status_delay"), publisher.GetInputPort("stamp_delay"))
    return rules

