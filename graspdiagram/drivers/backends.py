"""What the bridges need from a vendor library: measured states in, commands out.

Each backend is one small class behind one of these protocols (graspdiagram.drivers.franka,
graspdiagram.drivers.kortex); the bridges see nothing else, so tests drive them with fakes.
Units are SI: radians, rad/s, N m, metres, N.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


def _zeros() -> np.ndarray:
    return np.zeros(7)


@dataclass(frozen=True)
class ArmMeasurement:
    q: np.ndarray  # joint positions (rad)
    v: np.ndarray = field(default_factory=_zeros)  # joint velocities (rad/s)
    tau: np.ndarray = field(default_factory=_zeros)  # measured joint torques (N m)
    tau_external: np.ndarray = field(default_factory=_zeros)  # estimated external torques (N m)
    robot_mode: int = 2  # lcmt_panda_status.kMove unless the robot says otherwise
    robot_utime: int = 0  # the robot's own clock (us), 0 when it gives none
    success_rate: float = 1.0  # libfranka's control_command_success_rate


@dataclass(frozen=True)
class GripperMeasurement:
    width: float  # m between the fingers
    speed: float = 0.0  # m/s
    force: float = 0.0  # N


class GripperBackend(Protocol):
    def command_gripper(self, width: float, force: float) -> None:
        """Move to `width` (close onto an object with at most `force`); returns at once."""

    def read_gripper(self) -> GripperMeasurement:
        """The latest gripper state; returns at once."""


class PandaBackend(GripperBackend, Protocol):
    rate_hz: float  # how often the bridge reads and commands (libfranka: 1000)

    def read(self) -> ArmMeasurement:
        """The latest measured arm state (may block until the robot's next cycle)."""

    def command_positions(self, q: np.ndarray) -> None:
        """The joint positions the arm is to track (the backend keeps them smooth)."""

    def close(self) -> None:
        """Stop motion and disconnect."""


class Gen3Backend(GripperBackend, Protocol):
    rate_hz: float

    def read(self) -> ArmMeasurement: ...

    def command_velocities(self, v: np.ndarray) -> None:
        """Joint speeds (rad/s) until the next call."""

    def close(self) -> None: ...
