"""The arm behind the fake kortex_api (this fake's own, not Kinova's): one Gen3 7-DoF with a
Robotiq 2F-85, in degrees as Kortex speaks.

Every call through the fake's transports, routers, sessions and clients lands in ARM.calls as
(name, detail). The arm checks what the real one would refuse: a transport connected to its port
(TCP 10000, UDP 10001), a session created with its credentials on that router, single-level
servoing for joint speeds, 7 joint speeds with identifiers 0-6 within the Gen3's speed limits, a
gripper position between 0 and 1. Each RefreshFeedback advances the arm by STEP seconds at the
commanded speeds (the gripper by GRIPPER_STEP percent toward its target). `fail_on` makes a call
raise, `drop_sessions` ends every session (the arm keeps whatever speeds it had: the worst case).
"""

from __future__ import annotations

from kortex_api.autogen.messages import Base_pb2, BaseCyclic_pb2, Errors_pb2
from kortex_api.Exceptions.KServerException import KServerException

PORTS = {"TCP": 10000, "UDP": 10001}
STEP = 0.01  # s of arm time per RefreshFeedback
GRIPPER_STEP = 10.0  # percent per RefreshFeedback
# the Gen3 7-DoF's joint speed limits (large actuators 1-4: 1.39 rad/s, small 5-7: 1.22 rad/s), deg/s
SPEED_LIMITS_DEG = [79.64] * 4 + [69.90] * 3
START_DEG = [10.0, 15.0, 180.0, 230.0, 0.0, 55.0, 90.0]


class FakeGen3:
    def __init__(self, users=(("admin", "admin"),), start_deg=START_DEG):
        self.calls: list[tuple[str, dict]] = []
        self.users = set(users)
        self.sessions: dict[int, dict] = {}  # session id -> how it was created
        self._next_session = 1
        self.position_deg = [float(x) % 360.0 for x in start_deg]
        self.speed_deg = [0.0] * 7
        self.torque = [-3.0 + i for i in range(7)]  # N m, measured
        self.servoing_mode = Base_pb2.UNSPECIFIED_SERVOING_MODE
        self.gripper_percent, self.gripper_target, self.gripper_velocity = 0.0, 0.0, 0.0
        self.refreshes = 0
        self._failures: dict[str, list] = {}  # call name -> [calls to let through, exception]
        self._drop_after: int | None = None

    # -- what the tests use --
    def called(self, name: str) -> list[dict]:
        return [detail for call, detail in self.calls if call == name]

    def names(self) -> list[str]:
        return [call for call, _ in self.calls]

    def fail_on(self, name: str, exception: Exception, after: int = 0) -> None:
        """The call `name` (e.g. "BaseClient.SendJointSpeedsCommand") raises `exception` once, after
        `after` more of them went through."""
        self._failures[name] = [after, exception]

    def drop_sessions(self, after_refreshes: int = 0) -> None:
        """Every session ends (as when the arm's connection inactivity timeout lapses), now or once
        `after_refreshes` more RefreshFeedback calls went through."""
        if after_refreshes <= 0:
            self.calls.append(("ARM.sessions dropped", {"sessions": sorted(self.sessions)}))
            self.sessions.clear()
            self._drop_after = None
        else:
            self._drop_after = self.refreshes + after_refreshes

    # -- what the fake's classes call --
    def record(self, name: str, **detail) -> None:
        self.calls.append((name, detail))

    def create_session(self, router, info) -> None:
        self._connected(router)
        detail = {"transport": router.transport.kind, **info.to_dict()}
        self.record("SessionManager.CreateSession", **detail)
        if (info.username, info.password) not in self.users:
            raise KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.INVALID_PASSWORD,
                                   f"wrong username or password for {info.username!r}")
        session = self._next_session
        self._next_session += 1
        self.sessions[session] = detail
        router.session_id = session

    def close_session(self, router, options) -> None:
        self.record("SessionManager.CloseSession", transport=router.transport.kind, session=router.session_id,
                    timeout_ms=None if options is None else options.timeout_ms)
        self._connected(router)
        self._session(router)
        del self.sessions[router.session_id]
        router.session_id = None

    def rpc(self, router, name: str, request=None):
        self.record(name, transport=router.transport.kind, session=router.session_id,
                    request=None if request is None else request.to_dict())
        self._connected(router)
        self._session(router)
        failure = self._failures.get(name)
        if failure is not None:
            if failure[0] == 0:
                del self._failures[name]
                raise failure[1]
            failure[0] -= 1
        return getattr(self, "_" + name.split(".")[1])(request)

    def _connected(self, router) -> None:
        transport = router.transport
        if not transport.connected:
            raise OSError(f"{transport.kind} transport is not connected")

    def _session(self, router) -> None:
        if router.session_id not in self.sessions:
            raise KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.INVALID_SESSION,
                                   f"session {router.session_id} is not open")

    # -- the arm --
    def _SetServoingMode(self, request) -> None:
        _expect(request, Base_pb2.ServoingModeInformation)
        self.servoing_mode = request.servoing_mode

    def _SendJointSpeedsCommand(self, request) -> None:
        _expect(request, Base_pb2.JointSpeeds)
        if self.servoing_mode != Base_pb2.SINGLE_LEVEL_SERVOING:
            raise KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.WRONG_SERVOING_MODE,
                                   "joint speeds need single-level servoing")
        speeds = list(request.joint_speeds)
        if sorted(s.joint_identifier for s in speeds) != list(range(7)):
            raise KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.CONTROL_ACTUATOR_COUNT_MISMATCH,
                                   f"joint identifiers {[s.joint_identifier for s in speeds]}, not 0-6")
        for s in speeds:
            if abs(s.value) > SPEED_LIMITS_DEG[s.joint_identifier] + 0.01:
                raise KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.CONTROL_LARGE_SPEED,
                                       f"joint {s.joint_identifier}: {s.value:.2f} deg/s")
        for s in speeds:
            self.speed_deg[s.joint_identifier] = s.value

    def _Stop(self, request) -> None:
        self.speed_deg = [0.0] * 7

    def _SendGripperCommand(self, request) -> None:
        _expect(request, Base_pb2.GripperCommand)
        fingers = list(request.gripper.finger)
        if request.mode != Base_pb2.GRIPPER_POSITION or len(fingers) != 1 or not 0.0 <= fingers[0].value <= 1.0:
            raise KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.INVALID_PARAM,
                                   f"gripper mode {request.mode}, fingers {[f.to_dict() for f in fingers]}")
        self.gripper_target = 100.0 * fingers[0].value

    def _RefreshFeedback(self, request):
        self.refreshes += 1
        if self._drop_after is not None and self.refreshes > self._drop_after:
            self.drop_sessions()
            raise KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.INVALID_SESSION, "session closed by the arm")
        moves = zip(self.position_deg, self.speed_deg, strict=True)
        self.position_deg = [(q + v * STEP) % 360.0 for q, v in moves]
        error = self.gripper_target - self.gripper_percent
        step = max(-GRIPPER_STEP, min(GRIPPER_STEP, error))
        self.gripper_percent += step
        self.gripper_velocity = abs(step) / STEP
        feedback = BaseCyclic_pb2.Feedback()
        feedback.frame_id = self.refreshes
        for q, v, tau in zip(self.position_deg, self.speed_deg, self.torque, strict=True):
            actuator = feedback.actuators.add()
            actuator.position, actuator.velocity, actuator.torque = q, v, tau
        motor = feedback.interconnect.gripper_feedback.motor.add()
        motor.position, motor.velocity = self.gripper_percent, self.gripper_velocity
        return feedback


def _expect(request, message_type) -> None:
    if not isinstance(request, message_type):
        raise TypeError(f"expected {message_type.__name__}, got {type(request).__name__}")


ARM = FakeGen3()


def reset(**kwargs) -> FakeGen3:
    """A new arm for the next test (kwargs: users, start_deg)."""
    global ARM
    ARM = FakeGen3(**kwargs)
    return ARM
