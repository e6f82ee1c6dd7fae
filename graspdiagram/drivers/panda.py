"""The Panda bridge: lcmt_panda_command / lcmt_panda_status (drake-franka-driver's protocol, in
position mode) <-> a PandaBackend, plus the Franka Hand over lcmt_schunk_wsg_*.

Each tick (the backend's rate, 1 kHz on a robot) reads the arm, decides the joint target and
publishes PANDA_STATUS with the measured q, v, torques, the target (joint_position_desired) and
the control mode it runs (position). The target is the latest command's joint positions while
that command is fresh by the wall clock and asks for position mode with 7 positions; otherwise
(no command yet, a stale one, one for another mode: refused and logged) the arm holds the
joints measured when the hold began. drake-franka-driver holds its last accepted command
instead and ends its control loop on a wrong mode; here the bridge keeps publishing, so the
station's watchdog sees the hold rather than a silent driver.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Callable

import numpy as np
from drake import lcmt_panda_command, lcmt_panda_status

from graspdiagram.drivers.backends import ArmMeasurement, PandaBackend
from graspdiagram.drivers.gripper import GripperBridge
from graspdiagram.drivers.rules import Condition, HoldLatch, command_age, is_fresh
from graspdiagram.station.hardware.clock import wall_time

POSITION_MODE = lcmt_panda_status.CONTROL_MODE_POSITION
NUM_JOINTS = 7


@dataclass(frozen=True)
class PandaBridgeConfig:
    command_channel: str = "PANDA_COMMAND"
    status_channel: str = "PANDA_STATUS"
    hand_command_channel: str = "PANDA_HAND_COMMAND"
    hand_status_channel: str = "PANDA_HAND_STATUS"
    expiry: float = 0.1  # s: drake-franka-driver's --expire_sec


def panda_status(measured: ArmMeasurement, target: np.ndarray, utime: int) -> lcmt_panda_status:
    zeros = [0.0] * NUM_JOINTS
    message = lcmt_panda_status()
    message.utime = utime
    message.num_joints = NUM_JOINTS
    message.joint_position = [float(x) for x in measured.q]
    message.joint_position_desired = [float(x) for x in target]
    message.joint_velocity = [float(x) for x in measured.v]
    message.joint_velocity_desired = zeros
    message.joint_acceleration_desired = zeros
    message.joint_torque = [float(x) for x in measured.tau]
    message.joint_torque_desired = zeros
    message.joint_torque_external = [float(x) for x in measured.tau_external]
    message.control_command_success_rate = float(measured.success_rate)
    message.robot_mode = int(measured.robot_mode)
    message.robot_utime = int(measured.robot_utime)
    message.control_mode = POSITION_MODE
    return message


def refusal(command: lcmt_panda_command) -> str:
    """Why a command cannot run in position mode ("" when it can)."""
    if command.control_mode_expected != POSITION_MODE:
        return (f"command expects control mode {command.control_mode_expected}; this bridge runs "
                f"position mode ({POSITION_MODE})")
    if command.num_joint_position != NUM_JOINTS or command.num_joint_velocity or command.num_joint_torque:
        return (f"command has {command.num_joint_position} positions, {command.num_joint_velocity} "
                f"velocities, {command.num_joint_torque} torques; position mode takes {NUM_JOINTS} positions only")
    return ""


class PandaBridge:
    def __init__(self, lcm, backend: PandaBackend, config: PandaBridgeConfig = PandaBridgeConfig(),
                 clock: Callable[[], float] = wall_time):
        self._lcm, self._backend, self._config, self._clock = lcm, backend, config, clock
        self._command: lcmt_panda_command | None = None
        self._hold = HoldLatch()
        self.condition = Condition("panda bridge")
        self.target: np.ndarray | None = None  # the joint positions last sent to the backend
        self.hand = GripperBridge(lcm, backend, config.hand_command_channel, config.hand_status_channel, clock=clock)
        lcm.Subscribe(config.command_channel, self._on_command)

    def _on_command(self, data: bytes) -> None:
        self._command = lcmt_panda_command.decode(data)

    def _decide(self, measured: ArmMeasurement, now: float) -> np.ndarray:
        command = self._command
        if command is None:
            self.condition.set("holding: no command yet")
        elif why := refusal(command):
            self.condition.set("holding: refused a command", why, logging.ERROR)
        elif not is_fresh(command.utime, now, self._config.expiry):
            age = command_age(command.utime, now)
            self.condition.set("holding: stale command", f"{age:.3f} s old, expiry {self._config.expiry:.3f} s",
                               logging.WARNING)
        else:
            self._hold.release()
            self.condition.set("running")
            return np.asarray(command.joint_position, float)
        return self._hold.target(measured.q)

    def tick(self) -> None:
        measured = self._backend.read()
        now = self._clock()
        self.target = target = self._decide(measured, now)
        self._backend.command_positions(target)
        message = panda_status(measured, target, int(now * 1e6))
        self._lcm.Publish(self._config.status_channel, message.encode())
        self.hand.tick()
