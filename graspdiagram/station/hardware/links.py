"""What an arm's or a gripper's driver link gives the hardware station (arm-agnostic)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from pydrake.systems.framework import OutputPort

from graspdiagram.station.hardware.publish_gaps import PublishGaps
from graspdiagram.station.hardware.watchdog import StatusStream


@dataclass
class ArmLink:
    arm_state: OutputPort  # measured [q, v]
    status: OutputPort  # the Python-decoded status message, for the watchdog
    stream: StatusStream  # how the watchdog judges it
    connect_commands: Callable  # (CommandGate, holding output port) -> None
    command_gaps: PublishGaps  # the wall-clock gaps between the arm commands sent
