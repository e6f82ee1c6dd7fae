"""The gripper over lcmt_schunk_wsg_command / _status (the Franka Hand driver's protocol; the
Gen3's 2F-85 speaks the same on its own channels), through Drake's Schunk WSG systems.

gripper_command [width, force] -> (latched while holding) -> SchunkWsgCommandSender;
SchunkWsgStatusReceiver -> gripper_state [width, width rate, force]. A Python-decoded copy of
the status feeds the watchdog.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake import lcmt_schunk_wsg_command, lcmt_schunk_wsg_status
from pydrake.manipulation import SchunkWsgCommandSender, SchunkWsgStatusReceiver
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import Multiplexer

from graspdiagram.station.arms import ArmSpec
from graspdiagram.station.hardware.bus import add_publisher, add_subscriber
from graspdiagram.station.hardware.command_gate import GripperCommandHold
from graspdiagram.station.hardware.watchdog import StatusStream

DEFAULT_FORCE = 40.0  # N, as the simulated gripper servo's
COMMAND_PERIOD = 0.05  # s


@dataclass
class GripperLink:
    command: InputPort  # gripper_command [width, force]
    holding: InputPort
    gripper_state: OutputPort
    status: OutputPort  # Python-decoded status, for the watchdog
    stream: StatusStream


def add_wsg_gripper_link(builder: DiagramBuilder, lcm, spec: ArmSpec, command_channel: str, status_channel: str,
                         status_age_limit: float) -> GripperLink:
    hold = builder.AddNamedSystem("gripper_command_hold", GripperCommandHold(spec.max_width, DEFAULT_FORCE, COMMAND_PERIOD))
    sender = builder.AddNamedSystem("gripper_command_sender", SchunkWsgCommandSender(DEFAULT_FORCE))
    builder.Connect(hold.GetOutputPort("width"), sender.GetInputPort("position"))
    builder.Connect(hold.GetOutputPort("force"), sender.GetInputPort("force_limit"))
    publisher = add_publisher(builder, "gripper_command_publisher", command_channel, lcmt_schunk_wsg_command, lcm,
                              COMMAND_PERIOD, cpp=True)
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    cpp_status = add_subscriber(builder, "gripper_status_subscriber", status_channel, lcmt_schunk_wsg_status, lcm, cpp=True)
    receiver = builder.AddNamedSystem("gripper_status_receiver", SchunkWsgStatusReceiver())
    builder.Connect(cpp_status.get_output_port(), receiver.get_input_port())
    state = builder.AddNamedSystem("gripper_state", Multiplexer([2, 1]))
    builder.Connect(receiver.GetOutputPort("state"), state.get_input_port(0))
    builder.Connect(receiver.GetOutputPort("force"), state.get_input_port(1))
    py_status = add_subscriber(builder, "gripper_status_watch", status_channel, lcmt_schunk_wsg_status, lcm)
    return GripperLink(
        command=hold.GetInputPort("gripper_command"),
        holding=hold.GetInputPort("holding"),
        gripper_state=state.get_output_port(),
        status=py_status.get_output_port(),
        stream=StatusStream("gripper_status", status_channel, lcmt_schunk_wsg_status(), status_age_limit),
    )
