"""The Panda over drake-franka-driver's protocol: lcmt_panda_command / lcmt_panda_status.

Status: Drake's PandaStatusReceiver (C++ message) gives the measured [q, v]; a second,
Python-decoded subscription on the same channel feeds the watchdog (stamp, modes).
Commands: position mode (control_mode_expected = CONTROL_MODE_POSITION), the gate's joint
targets, stamped by the station's clock (the wall clock with a real arm) when published.
Drake's PandaCommandSender stamps the context time, which the driver compares with its wall
clock and drops as expired, hence PandaPositionCommand here.
"""

from __future__ import annotations

from drake import lcmt_panda_command, lcmt_panda_status
from pydrake.common.value import AbstractValue
from pydrake.manipulation import PandaStatusReceiver
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Multiplexer

from graspdiagram.station.hardware.bus import GatedPublisher, add_subscriber
from graspdiagram.station.hardware.clock import Clock
from graspdiagram.station.hardware.links import ArmLink
from graspdiagram.station.hardware.watchdog import StatusStream

POSITION_MODE = lcmt_panda_status.CONTROL_MODE_POSITION


def position_command(q) -> lcmt_panda_command:
    message = lcmt_panda_command()
    message.control_mode_expected = POSITION_MODE
    message.num_joint_position = len(q)
    message.joint_position = [float(x) for x in q]
    message.num_joint_velocity = 0
    message.joint_velocity = []
    message.num_joint_torque = 0
    message.joint_torque = []
    return message


class PandaPositionCommand(LeafSystem):
    """q_command (7) -> lcmt_panda_command in position mode (utime set by the publisher)."""

    def __init__(self):
        super().__init__()
        self._q = self.DeclareVectorInputPort("q_command", 7)
        self.DeclareAbstractOutputPort("lcmt_panda_command", lambda: AbstractValue.Make(lcmt_panda_command()),
                                       lambda context, output: output.set_value(position_command(self._q.Eval(context))))


def add_panda_link(builder: DiagramBuilder, lcm, command_channel: str, status_channel: str,
                   status_age_limit: float, period: float, clock: Clock) -> ArmLink:
    cpp_status = add_subscriber(builder, "panda_status_subscriber", status_channel, lcmt_panda_status, lcm, cpp=True)
    receiver = builder.AddNamedSystem("panda_status_receiver", PandaStatusReceiver(7))
    builder.Connect(cpp_status.get_output_port(), receiver.get_input_port())
    state = builder.AddNamedSystem("panda_arm_state", Multiplexer([7, 7]))
    builder.Connect(receiver.GetOutputPort("position_measured"), state.get_input_port(0))
    builder.Connect(receiver.GetOutputPort("velocity_measured"), state.get_input_port(1))
    py_status = add_subscriber(builder, "panda_status_watch", status_channel, lcmt_panda_status, lcm)
    command = builder.AddNamedSystem("panda_command", PandaPositionCommand())
    publisher = builder.AddNamedSystem("panda_command_publisher", GatedPublisher(
        command_channel, lcm, period, lcmt_panda_command(), stamp=clock))
    builder.Connect(command.get_output_port(), publisher.GetInputPort("message"))

    def connect_commands(gate, holding):
        builder.Connect(gate.GetOutputPort("q_command"), command.get_input_port())
        builder.Connect(gate.GetOutputPort("active"), publisher.GetInputPort("active"))

    return ArmLink(
        arm_state=state.get_output_port(),
        status=py_status.get_output_port(),
        stream=StatusStream("arm_status", status_channel, lcmt_panda_status(), status_age_limit, POSITION_MODE),
        connect_commands=connect_commands,
        command_gaps=publisher.gaps,
    )
