"""The Gen3Backend over Kinova's Kortex API: BaseCyclic feedback (UDP, port 10001) for the
measured joints and the 2F-85, Base joint speed and gripper commands (TCP, port 10000).

kortex_api is not on PyPI: Kinova ships the wheel (kortex_api-2.x-py3-none-any.whl, from
Kinova's Kortex releases), and it needs protobuf 3.20, which conflicts with this project's
protobuf, so the Gen3 bridge runs in its own virtual environment (see KORTEX_FIX). Kortex
speaks degrees: joint angles 0-360 (wrapped here to [-pi, pi)), speeds in deg/s; the 2F-85's
position is 0 (open, 85 mm) to 100 % (closed) in feedback, a 0-1 fraction in commands.
"""

from __future__ import annotations

import importlib
import math

import numpy as np

from graspdiagram.drivers.backends import ArmMeasurement, GripperMeasurement
from graspdiagram.errors import DriverError

KORTEX_FIX = (
    "install Kinova's kortex_api wheel in a separate environment (it pins protobuf 3.20): "
    "python3 -m venv ~/gen3-env && ~/gen3-env/bin/pip install kortex_api-2.6.0.post3-py3-none-any.whl "
    "'protobuf==3.20.*' drake==1.51.1 tqdm && ~/gen3-env/bin/pip install --no-deps /path/to/graspdiagram, "
    "then run ~/gen3-env/bin/python -m graspdiagram.commands.driver gen3 --ip IP "
    "(PROTOCOL_BUFFERS_PYTHON_IMPLEMENTATION=python if protobuf 3.20 has no compiled module for this Python)")
TCP_PORT, UDP_PORT = 10000, 10001
STROKE = 0.085  # m, the 2F-85's opening


def import_kortex():
    try:
        return {name: importlib.import_module(f"kortex_api.{name}") for name in (
            "TCPTransport", "UDPTransport", "RouterClient", "SessionManager",
            "autogen.client_stubs.BaseClientRpc", "autogen.client_stubs.BaseCyclicClientRpc",
            "autogen.messages.Session_pb2", "autogen.messages.Base_pb2")}
    except ImportError as err:
        raise DriverError(f"the Gen3 bridge needs Kinova's kortex_api, which is not importable here ({err})",
                          KORTEX_FIX) from err


def wrap(angle_rad: np.ndarray) -> np.ndarray:
    return (np.asarray(angle_rad) + math.pi) % (2 * math.pi) - math.pi


class KortexBackend:
    rate_hz = 100.0  # Kortex high-level joint speed commands: 40-100 Hz

    def __init__(self, ip: str, username: str = "admin", password: str = "admin"):
        k = import_kortex()
        self._base_pb2 = k["autogen.messages.Base_pb2"]
        self._sessions, self._transports = [], []
        routers = []
        for transport_cls, port in ((k["TCPTransport"].TCPTransport, TCP_PORT), (k["UDPTransport"].UDPTransport, UDP_PORT)):
            transport = transport_cls()
            router = k["RouterClient"].RouterClient(transport, k["RouterClient"].RouterClient.basicErrorCallback)
            transport.connect(ip, port)
            info = k["autogen.messages.Session_pb2"].CreateSessionInfo()
            info.username, info.password = username, password
            info.session_inactivity_timeout, info.connection_inactivity_timeout = 60000, 2000
            session = k["SessionManager"].SessionManager(router)
            session.CreateSession(info)
            self._sessions.append(session)
            self._transports.append(transport)
            routers.append(router)
        self._base = k["autogen.client_stubs.BaseClientRpc"].BaseClient(routers[0])
        self._cyclic = k["autogen.client_stubs.BaseCyclicClientRpc"].BaseCyclicClient(routers[1])
        mode = self._base_pb2.ServoingModeInformation()
        mode.servoing_mode = self._base_pb2.SINGLE_LEVEL_SERVOING
        self._base.SetServoingMode(mode)
        self._feedback = self._cyclic.RefreshFeedback()
        self._moving = False

    def read(self) -> ArmMeasurement:
        self._feedback = feedback = self._cyclic.RefreshFeedback()
        actuators = feedback.actuators
        return ArmMeasurement(q=wrap(np.radians([a.position for a in actuators])),
                              v=np.radians([a.velocity for a in actuators]),
                              tau=np.array([a.torque for a in actuators], float))

    def command_velocities(self, v: np.ndarray) -> None:
        if not np.any(v):
            if self._moving:
                self._base.Stop()
                self._moving = False
            return
        speeds = self._base_pb2.JointSpeeds()
        for i, value in enumerate(np.degrees(v)):
            joint = speeds.joint_speeds.add()
            joint.joint_identifier, joint.value, joint.duration = i, float(value), 0
        self._base.SendJointSpeedsCommand(speeds)
        self._moving = True

    def command_gripper(self, width: float, force: float) -> None:
        command = self._base_pb2.GripperCommand()
        command.mode = self._base_pb2.GRIPPER_POSITION
        finger = command.gripper.finger.add()
        finger.finger_identifier, finger.value = 1, float(np.clip(1.0 - width / STROKE, 0.0, 1.0))
        self._base.SendGripperCommand(command)

    def read_gripper(self) -> GripperMeasurement:
        motor = self._feedback.interconnect.gripper_feedback.motor[0]
        return GripperMeasurement(width=STROKE * (1.0 - motor.position / 100.0),
                                  speed=-STROKE * motor.velocity / 100.0, force=0.0)

    def close(self) -> None:
        self._base.Stop()
        for session in self._sessions:
            session.CloseSession()
        for transport in self._transports:
            transport.disconnect()
