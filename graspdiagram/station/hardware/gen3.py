"""The Kinova Gen3 over lcmt_jaco_command / lcmt_jaco_status (Drake has no Kinova systems).

The arm takes joint velocities (Kortex joint speed commands, 40-100 Hz): the gate's target
rate plus a proportional pull toward the target, within the velocity limits; zero while the
station holds. Positions ride along in joint_position (the targets). Status: [q, v] from the
message; the gripper has its own channels (graspdiagram.station.hardware.gripper).
"""

from __future__ import annotations

import numpy as np
from drake import lcmt_jaco_command, lcmt_jaco_status
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from graspdiagram.station import ports
from graspdiagram.station.hardware.bus import GatedPublisher, add_subscriber
from graspdiagram.station.hardware.clock import Clock
from graspdiagram.station.hardware.links import ArmLink
from graspdiagram.station.hardware.watchdog import StatusStream

TRACKING_GAIN = 10.0  # 1/s: pull toward the target on top of its rate


def jaco_status(q, v, tau=None, tau_external=None, utime: int = 0) -> lcmt_jaco_status:
    """The arm's measured joints as lcmt_jaco_status (no fingers: the gripper has its own
    channels; torques zero where not measured)."""
    n = len(q)
    message = lcmt_jaco_status()
    message.utime = int(utime)
    message.num_joints = n
    message.joint_position = [float(x) for x in q]
    message.joint_velocity = [float(x) for x in v]
    message.joint_torque = [float(x) for x in (tau if tau is not None else np.zeros(n))]
    message.joint_torque_external = [float(x) for x in (tau_external if tau_external is not None else np.zeros(n))]
    message.joint_current = [0.0] * n
    message.num_fingers = 0
    message.finger_position = []
    message.finger_velocity = []
    message.finger_torque = []
    message.finger_torque_external = []
    message.finger_current = []
    return message


def jaco_command(q, v) -> lcmt_jaco_command:
    message = lcmt_jaco_command()
    message.num_joints = len(q)
    message.joint_position = [float(x) for x in q]
    message.joint_velocity = [float(x) for x in v]
    message.num_fingers = 0
    message.finger_position = []
    message.finger_velocity = []
    return message


class JacoStatusReceiver(LeafSystem):
    """lcmt_jaco_status (Python message) -> arm_state [q, v] (zeros before the first one)."""

    def __init__(self, num_joints: int = 7):
        super().__init__()
        self._n = num_joints
        self._status = self.DeclareAbstractInputPort("lcmt_jaco_status", AbstractValue.Make(lcmt_jaco_status()))
        self.DeclareVectorOutputPort(ports.ARM_STATE, 2 * num_joints, self._calc)

    def _calc(self, context, output: BasicVector):
        message = self._status.Eval(context)
        if message.num_joints != self._n:
            output.SetFromVector(np.zeros(2 * self._n))
            return
        output.SetFromVector(np.concatenate([message.joint_position, message.joint_velocity]))


class JacoVelocityCommand(LeafSystem):
    """q_command, v_command, arm_state, holding -> lcmt_jaco_command (utime set by the publisher)."""

    def __init__(self, v_max: np.ndarray):
        super().__init__()
        self._v_max = np.asarray(v_max, float)
        self._q = self.DeclareVectorInputPort("q_command", 7)
        self._v = self.DeclareVectorInputPort("v_command", 7)
        self._state = self.DeclareVectorInputPort(ports.ARM_STATE, 14)
        self._holding = self.DeclareAbstractInputPort("holding", AbstractValue.Make(True))
        self.DeclareAbstractOutputPort("lcmt_jaco_command", lambda: AbstractValue.Make(lcmt_jaco_command()), self._calc)

    def velocity(self, context) -> np.ndarray:
        if self._holding.Eval(context):
            return np.zeros(7)
        q_cmd, q = self._q.Eval(context), self._state.Eval(context)[:7]
        v = self._v.Eval(context) + TRACKING_GAIN * (q_cmd - q)
        return np.clip(v, -self._v_max, self._v_max)

    def _calc(self, context, output):
        output.set_value(jaco_command(self._q.Eval(context), self.velocity(context)))


def add_gen3_link(builder: DiagramBuilder, lcm, command_channel: str, status_channel: str,
                  status_age_limit: float, period: float, v_max: np.ndarray, clock: Clock) -> ArmLink:
    status = add_subscriber(builder, "gen3_status_subscriber", status_channel, lcmt_jaco_status, lcm)
    receiver = builder.AddNamedSystem("gen3_status_receiver", JacoStatusReceiver())
    builder.Connect(status.get_output_port(), receiver.get_input_port())
    command = builder.AddNamedSystem("gen3_command", JacoVelocityCommand(v_max))
    builder.Connect(receiver.get_output_port(), command.GetInputPort(ports.ARM_STATE))
    publisher = builder.AddNamedSystem("gen3_command_publisher", GatedPublisher(
        command_channel, lcm, period, lcmt_jaco_command(), stamp=clock))
    builder.Connect(command.get_output_port(), publisher.GetInputPort("message"))

    def connect_commands(gate, holding):
        builder.Connect(gate.GetOutputPort("q_command"), command.GetInputPort("q_command"))
        builder.Connect(gate.GetOutputPort("v_command"), command.GetInputPort("v_command"))
        builder.Connect(holding, command.GetInputPort("holding"))
        builder.Connect(gate.GetOutputPort("active"), publisher.GetInputPort("active"))

    return ArmLink(
        arm_state=receiver.get_output_port(),
        status=status.get_output_port(),
        stream=StatusStream("arm_status", status_channel, lcmt_jaco_status(), status_age_limit),
        connect_commands=connect_commands,
        command_gaps=publisher.gaps,
    )
