"""hwsim's gripper: lcmt_schunk_wsg_command in (Drake's SchunkWsgCommandReceiver), the
simulated gripper's [width, rate, force] out as lcmt_schunk_wsg_status, stamped by hwsim's clock."""

from __future__ import annotations

from drake import lcmt_schunk_wsg_command, lcmt_schunk_wsg_status
from pydrake.common.value import AbstractValue
from pydrake.manipulation import SchunkWsgCommandReceiver
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Multiplexer

from graspdiagram.hwsim.joint_station import JointStation
from graspdiagram.station import ports
from graspdiagram.station.hardware.bus import GatedPublisher, add_subscriber
from graspdiagram.station.hardware.clock import Clock
from graspdiagram.station.hardware.gripper import DEFAULT_FORCE

STATUS_PERIOD = 0.02  # s


class WsgStatusMessage(LeafSystem):
    """gripper_state [width, rate, force] -> lcmt_schunk_wsg_status (mm, mm/s, N)."""

    def __init__(self):
        super().__init__()
        self._state = self.DeclareVectorInputPort(ports.GRIPPER_STATE, 3)
        self.DeclareAbstractOutputPort("lcmt_schunk_wsg_status", lambda: AbstractValue.Make(lcmt_schunk_wsg_status()),
                                       self._calc)

    def _calc(self, context, output):
        width, rate, force = self._state.Eval(context)
        message = lcmt_schunk_wsg_status()
        message.actual_position_mm = 1000.0 * float(width)
        message.actual_speed_mm_per_s = 1000.0 * float(rate)
        message.actual_force = float(force)
        output.set_value(message)


def add_wsg_gripper_robot(builder: DiagramBuilder, lcm, station: JointStation, max_width: float,
                          command_channel: str, status_channel: str, clock: Clock) -> None:
    command = add_subscriber(builder, "gripper_command_subscriber", command_channel, lcmt_schunk_wsg_command, lcm, cpp=True)
    receiver = builder.AddNamedSystem("gripper_command_receiver", SchunkWsgCommandReceiver(max_width, DEFAULT_FORCE))
    builder.Connect(command.get_output_port(), receiver.get_input_port())
    mux = builder.AddNamedSystem("gripper_command", Multiplexer([1, 1]))
    builder.Connect(receiver.GetOutputPort("position"), mux.get_input_port(0))
    builder.Connect(receiver.GetOutputPort("force_limit"), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), station.GetInputPort(ports.GRIPPER_COMMAND))
    status = builder.AddNamedSystem("gripper_status", WsgStatusMessage())
    builder.Connect(station.GetOutputPort(ports.GRIPPER_STATE), status.get_input_port())
    publisher = builder.AddNamedSystem("gripper_status_publisher", GatedPublisher(
        status_channel, lcm, STATUS_PERIOD, lcmt_schunk_wsg_status(), stamp=clock))
    builder.Connect(status.get_output_port(), publisher.GetInputPort("message"))
