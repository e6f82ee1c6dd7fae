"""The Gen3 bridge: lcmt_jaco_command / lcmt_jaco_status (the hardware station's Gen3 link) <->
a Gen3Backend (Kortex joint speeds and BaseCyclic feedback), plus the 2F-85 over
lcmt_schunk_wsg_* on its own channels.

The station sends joint velocities (rad/s, its target rate plus a pull toward the target) in
joint_velocity, and the targets in joint_position. Each tick the bridge sends the latest
command's velocities, clipped to the joints' speed limits, while that command is fresh by the
wall clock and names 7 joints; otherwise zero speed. lcmt_jaco_status carries the measured
q, v and torques, no fingers (the gripper has its own channels).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from drake import lcmt_jaco_command

from graspdiagram.drivers.backends import Gen3Backend
from graspdiagram.drivers.gripper import GripperBridge
from graspdiagram.drivers.rules import Condition, command_age, is_fresh
from graspdiagram.station.hardware.clock import wall_time
from graspdiagram.station.hardware.gen3 import jaco_status

NUM_JOINTS = 7
# Kinova's joint speed limits for the Gen3 7-DoF (large actuators 1-4, small 5-7), rad/s
GEN3_SPEED_LIMITS = [1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22]


@dataclass(frozen=True)
class Gen3BridgeConfig:
    command_channel: str = "KINOVA_GEN3_COMMAND"
    status_channel: str = "KINOVA_GEN3_STATUS"
    gripper_command_channel: str = "ROBOTIQ_2F85_COMMAND"
    gripper_status_channel: str = "ROBOTIQ_2F85_STATUS"
    expiry: float = 0.1  # s
    speed_limits: list[float] = field(default_factory=lambda: list(GEN3_SPEED_LIMITS))


class Gen3Bridge:
    def __init__(self, lcm, backend: Gen3Backend, config: Gen3BridgeConfig = Gen3BridgeConfig(),
                 clock: Callable[[], float] = wall_time):
        self._lcm, self._backend, self._config, self._clock = lcm, backend, config, clock
        self._limits = np.asarray(config.speed_limits, float)
        self._command: lcmt_jaco_command | None = None
        self.condition = Condition("gen3 bridge")
        self.velocity = np.zeros(NUM_JOINTS)  # the joint speeds last sent to the backend
        self.gripper = GripperBridge(lcm, backend, config.gripper_command_channel, config.gripper_status_channel,
                                     clock=clock)
        lcm.Subscribe(config.command_channel, self._on_command)

    def _on_command(self, data: bytes) -> None:
        self._command = lcmt_jaco_command.decode(data)

    def _decide(self, now: float) -> np.ndarray:
        command = self._command
        if command is None:
            self.condition.set("zero speed: no command yet")
        elif command.num_joints != NUM_JOINTS or len(command.joint_velocity) != NUM_JOINTS:
            self.condition.set("zero speed: refused a command", f"{command.num_joints} joints, not {NUM_JOINTS}",
                               logging.ERROR)
        elif not is_fresh(command.utime, now, self._config.expiry):
            age = command_age(command.utime, now)
            self.condition.set("zero speed: stale command", f"{age:.3f} s old, expiry {self._config.expiry:.3f} s",
                               logging.WARNING)
        else:
            self.condition.set("running")
            return np.clip(np.asarray(command.joint_velocity, float), -self._limits, self._limits)
        return np.zeros(NUM_JOINTS)

    def tick(self) -> None:
        measured = self._backend.read()
        now = self._clock()
        self.velocity = self._decide(now)
        self._backend.command_velocities(self.velocity)
        self._lcm.Publish(self._config.status_channel, jaco_status(measured.q, measured.v, measured.tau, measured.tau_external, int(now * 1e6)).encode())
        self.gripper.tick()
