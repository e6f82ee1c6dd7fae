"""The Gen3Backend over Kinova's Kortex API: BaseCyclic feedback (UDP, port 10001) for the
measured joints and the 2F-85, Base joint speed and gripper commands (TCP, port 10000).

kortex_api is not on PyPI: Kinova ships the wheel (kortex_api-2.x-py3-none-any.whl, from
Kinova's Kortex releases), and it needs protobuf 3.20, which conflicts with this project's
protobuf, so the Gen3 bridge runs in its own virtual environment (see KORTEX_FIX). Kortex
speaks degrees: joint angles 0-360 (wrapped here to [-pi, pi)), speeds in deg/s; the 2F-85's
position is 0 (open, 85 mm) to 100 % (closed) in feedback, a 0-1 fraction in commands.

A Kortex call that fails (a KServerException: the arm refused it, or the session lapsed) ends the
bridge with a DriverError naming the call and Kortex's error codes, after a Stop (which a lapsed
session refuses too); close() then closes what is still open, whatever fails. A refused gripper
command is logged and the arm goes on, as with the Franka Hand. tests/fake_kortex/ is a fake
kortex_api that the tests run this backend against.
"""

from __future__ import annotations

import importlib
import logging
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
KORTEX_ERROR_FIX = ("look at the arm in Kinova's Web App (a fault, the e-stop, another session in control), clear it, "
                    "check the network link to the arm, then start the bridge again")
TCP_PORT, UDP_PORT = 10000, 10001
STROKE = 0.085  # m, the 2F-85's opening
CLOSE_TIMEOUT_MS = 1000  # how long closing a session may wait for the arm (Kinova's examples: 1 s)

log = logging.getLogger("graspdiagram.drivers")


def import_kortex():
    try:
        return {name: importlib.import_module(f"kortex_api.{name}") for name in (
            "TCPTransport", "UDPTransport", "RouterClient", "SessionManager",
            "autogen.client_stubs.BaseClientRpc", "autogen.client_stubs.BaseCyclicClientRpc",
            "autogen.messages.Session_pb2", "autogen.messages.Base_pb2")}
    except (ImportError, AttributeError) as err:  # AttributeError: an old protobuf on Python 3.10+ (collections)
        raise DriverError(f"the Gen3 bridge needs Kinova's kortex_api, which is not importable here ({err})",
                          KORTEX_FIX) from err


def describe(err: BaseException) -> str:
    """A Kortex exception in one line, with the error and sub-error codes a KServerException carries."""
    try:
        text = f"{type(err).__name__}: {err}"
    except Exception:  # Kinova's example guards str() of a KServerException too
        text = type(err).__name__
    if callable(getattr(err, "get_error_code", None)):
        try:
            text += f" (Kortex error code {err.get_error_code()}, sub-code {err.get_error_sub_code()})"
        except Exception:
            pass
    return text


def wrap(angle_rad: np.ndarray) -> np.ndarray:
    return (np.asarray(angle_rad) + math.pi) % (2 * math.pi) - math.pi


class KortexBackend:
    rate_hz = 100.0  # Kortex high-level joint speed commands: 40-100 Hz

    def __init__(self, ip: str, username: str = "admin", password: str = "admin"):
        k = import_kortex()
        self._base_pb2 = k["autogen.messages.Base_pb2"]
        self._send_options = k["RouterClient"].RouterClientSendOptions
        self._sessions, self._transports = [], []
        self._base = None
        self._moving = False
        self._closed = False
        try:
            self._open(k, ip, username, password)
        except Exception as err:
            self.close()
            raise DriverError(f"could not open a Kortex session with the Gen3 at {ip} as {username!r}: {describe(err)}",
                              "check the arm's address, that it is powered and reachable (TCP 10000, UDP 10001), "
                              "and the username and password (--username, --password)") from err

    def _open(self, k, ip: str, username: str, password: str) -> None:
        routers = []
        for transport_cls, port in ((k["TCPTransport"].TCPTransport, TCP_PORT), (k["UDPTransport"].UDPTransport, UDP_PORT)):
            transport = transport_cls()
            router = k["RouterClient"].RouterClient(transport, k["RouterClient"].RouterClient.basicErrorCallback)
            transport.connect(ip, port)
            self._transports.append(transport)
            info = k["autogen.messages.Session_pb2"].CreateSessionInfo()
            info.username, info.password = username, password
            info.session_inactivity_timeout, info.connection_inactivity_timeout = 60000, 2000
            session = k["SessionManager"].SessionManager(router)
            session.CreateSession(info)
            self._sessions.append(session)
            routers.append(router)
        self._base = k["autogen.client_stubs.BaseClientRpc"].BaseClient(routers[0])
        self._cyclic = k["autogen.client_stubs.BaseCyclicClientRpc"].BaseCyclicClient(routers[1])
        mode = self._base_pb2.ServoingModeInformation()
        mode.servoing_mode = self._base_pb2.SINGLE_LEVEL_SERVOING
        self._base.SetServoingMode(mode)
        self._feedback = self._cyclic.RefreshFeedback()

    def _call(self, what: str, method, *args):
        """A Kortex call; if it fails, a Stop, then a DriverError saying what failed and how the Stop went."""
        try:
            return method(*args)
        except Exception as err:
            try:
                self._base.Stop()
                self._moving = False
                stopped = "the arm was sent Stop"
            except Exception as stop_err:
                stopped = f"Stop failed too ({describe(stop_err)})"
            raise DriverError(f"the Gen3's Kortex call {what} failed: {describe(err)}; {stopped}",
                              KORTEX_ERROR_FIX) from err

    def read(self) -> ArmMeasurement:
        self._feedback = feedback = self._call("BaseCyclic.RefreshFeedback", self._cyclic.RefreshFeedback)
        actuators = feedback.actuators
        return ArmMeasurement(q=wrap(np.radians([a.position for a in actuators])),
                              v=np.radians([a.velocity for a in actuators]),
                              tau=np.array([a.torque for a in actuators], float))

    def command_velocities(self, v: np.ndarray) -> None:
        if not np.any(v):
            if self._moving:
                self._call("Base.Stop", self._base.Stop)
                self._moving = False
            return
        speeds = self._base_pb2.JointSpeeds()
        for i, value in enumerate(np.degrees(v)):
            joint = speeds.joint_speeds.add()
            joint.joint_identifier, joint.value, joint.duration = i, float(value), 0
        self._call("Base.SendJointSpeedsCommand", self._base.SendJointSpeedsCommand, speeds)
        self._moving = True

    def command_gripper(self, width: float, force: float) -> None:
        command = self._base_pb2.GripperCommand()
        command.mode = self._base_pb2.GRIPPER_POSITION
        finger = command.gripper.finger.add()
        finger.finger_identifier, finger.value = 1, float(np.clip(1.0 - width / STROKE, 0.0, 1.0))
        try:
            self._base.SendGripperCommand(command)
        except Exception as err:  # as GripperWorker does for the Franka Hand: the arm goes on
            log.error("gen3: the gripper command to %.3f m failed: %s", width, describe(err))

    def read_gripper(self) -> GripperMeasurement:
        motors = self._feedback.interconnect.gripper_feedback.motor
        if not len(motors):
            raise DriverError("the Gen3's feedback has no gripper (interconnect.gripper_feedback is empty)",
                              "connect the Robotiq 2F-85 to the arm's tool port and check it in Kinova's Web App")
        motor = motors[0]
        return GripperMeasurement(width=STROKE * (1.0 - motor.position / 100.0),
                                  speed=-STROKE * motor.velocity / 100.0, force=0.0)

    def close(self) -> None:
        """Stop, close both sessions, disconnect both transports: each step tried whatever failed
        before it (logged); a second call does nothing."""
        if self._closed:
            return
        self._closed = True
        if self._base is not None:
            try:
                self._base.Stop()
            except Exception as err:
                log.error("gen3: Stop on close failed: %s", describe(err))
        options = self._send_options()
        options.timeout_ms = CLOSE_TIMEOUT_MS
        for session in self._sessions:
            try:
                session.CloseSession(options)
            except Exception as err:
                log.warning("gen3: closing a Kortex session failed: %s", describe(err))
        for transport in self._transports:
            try:
                transport.disconnect()
            except Exception as err:
                log.warning("gen3: disconnecting a Kortex transport failed: %s", describe(err))
        self._sessions, self._transports = [], []
