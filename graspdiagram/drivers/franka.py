"""PandaBackends over libfranka, one per Python binding: franky (franky-control), pylibfranka and
panda-python. Each bundles its own libfranka build, so only one can be imported in a process;
each is imported lazily here, when its backend is opened. Every backend turns libfranka's
realtime check off (RealtimeConfig ignore): off a PREEMPT_RT kernel libfranka otherwise refuses
to start; on one, the 1 kHz loop may still miss cycles under load (watch the success rate in
PANDA_STATUS).

- franky: the target goes to franky's asynchronous JointMotion (Ruckig replans each change).
- pylibfranka: the bridge's loop is libfranka's 1 kHz loop (readOnce/writeOnce), the target
  stepped through RateLimiter.
- panda-python: panda_py's JointPosition controller tracks the target in its own thread.
The Franka Hand: move to open, grasp (with the force) to close, through GripperWorker. pylibfranka
0.21's calls hold Python's GIL while they block (Gripper.move for the whole motion), so its hand
runs in a child process (HandProcess): in a thread it would stop the 1 kHz loop for each move.
"""

from __future__ import annotations

import importlib
import multiprocessing
import time
from typing import Callable

import numpy as np

from graspdiagram.drivers.backends import ArmMeasurement, GripperMeasurement
from graspdiagram.drivers.gripper import GripperWorker
from graspdiagram.drivers.rate_limit import PANDA_A_MAX, PANDA_V_MAX, RateLimiter
from graspdiagram.errors import DriverError

# backend name -> (module, pip package)
FRANKA_BACKENDS = {"franky": ("franky", "franky-control"), "pylibfranka": ("pylibfranka", "pylibfranka"),
                   "panda-python": ("panda_py", "panda-python")}
HAND_SPEED = 0.1  # m/s
HAND_FORCE_MAX = 70.0  # N, the Franka Hand's continuous force
GRASP_EPSILON = 0.08  # m: a grasp counts wherever the fingers stop (the station checks the width)
HAND_STATE_PERIOD = 0.01  # s: how often HandProcess's child passes on a new hand state
VELOCITY_FRACTION, ACCELERATION_FRACTION = 0.5, 0.3  # of Franka's limits, for RateLimiter


def import_backend(backend: str):
    module, package = FRANKA_BACKENDS[backend]
    try:
        return importlib.import_module(module)
    except ImportError as err:
        others = ", ".join(p for m, p in FRANKA_BACKENDS.values() if p != package)
        raise DriverError(
            f"the {backend} backend needs the Python package {package}, which is not importable here ({err})",
            f"pip install {package} on the robot computer (franky-control and pylibfranka bundle libfranka 0.21 "
            f"for the FR3, panda-python libfranka 0.9 for the older Panda); install only one of {package}, "
            f"{others}: each bundles its own libfranka and they cannot share one process") from err


def franka_measurement(state) -> ArmMeasurement:
    """libfranka's RobotState (any of the bindings) -> ArmMeasurement."""
    return ArmMeasurement(q=np.array(state.q, float), v=np.array(state.dq, float), tau=np.array(state.tau_J, float),
                          tau_external=np.array(state.tau_ext_hat_filtered, float), robot_mode=int(state.robot_mode),
                          success_rate=float(state.control_command_success_rate))


def franka_hand(gripper, read_state: Callable[[], object]) -> GripperWorker:
    """A GripperWorker over a libfranka Gripper (move / grasp block until the fingers stop)."""
    last = {"width": None, "time": 0.0, "force": 0.0}

    def run(width: float, force: float) -> None:
        current = last["width"] if last["width"] is not None else width
        if force > 0 and width < current - 0.002:
            last["force"] = min(force, HAND_FORCE_MAX)
            gripper.grasp(width, HAND_SPEED, last["force"], GRASP_EPSILON, GRASP_EPSILON)
        else:
            last["force"] = 0.0
            gripper.move(width, HAND_SPEED)

    def read() -> GripperMeasurement:
        state = read_state()  # blocks until the hand's next state
        now = time.monotonic()
        speed = 0.0 if last["width"] is None else (state.width - last["width"]) / max(now - last["time"], 1e-3)
        last["width"], last["time"] = state.width, now
        return GripperMeasurement(state.width, speed, last["force"] if state.is_grasped else 0.0)

    return GripperWorker(run, read, GripperMeasurement(width=float(read_state().width)))


def _hand_process_main(backend: str, robot_ip: str, conn) -> None:
    """The child process of HandProcess: a GripperWorker over its own libfranka Gripper; gripper
    commands in, each new state out ("state", GripperMeasurement), through `conn`."""
    try:
        gripper = import_backend(backend).Gripper(robot_ip)
        worker = franka_hand(gripper, gripper.read_once)
    except Exception as err:  # sent to the parent, which raises it as a DriverError
        conn.send(("error", f"{type(err).__name__}: {err}"))
        return
    sent = worker.read_gripper()
    conn.send(("state", sent))
    try:
        while True:
            if conn.poll(HAND_STATE_PERIOD):
                message = conn.recv()
                if message[0] == "close":
                    break
                worker.command_gripper(*message[1:])
            state = worker.read_gripper()
            if state != sent:
                conn.send(("state", state))
                sent = state
    except (EOFError, OSError):  # the parent is gone
        pass
    finally:
        worker.close()


class HandProcess:
    """The Franka Hand through a binding whose blocking calls hold the GIL (pylibfranka): its
    GripperWorker runs in a child process with its own connection to the hand, so the arm's loop
    in this process never waits on a move. Same calls as GripperWorker."""

    def __init__(self, backend: str, robot_ip: str, timeout: float = 20.0):
        context = multiprocessing.get_context("spawn")  # no fork of a process holding libfranka's threads
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_hand_process_main, args=(backend, robot_ip, child),
                                        name="franka-hand", daemon=True)
        self._process.start()
        child.close()
        message = self._conn.recv() if self._conn.poll(timeout) else ("error", f"no answer in {timeout:.0f} s")
        if message[0] != "state":
            self.close()
            raise DriverError(f"the Franka Hand at {robot_ip} did not start ({backend}): {message[1]}",
                              "check that the hand is connected and initialised in Franka Desk")
        self._latest: GripperMeasurement = message[1]

    def command_gripper(self, width: float, force: float) -> None:
        self._conn.send(("command", float(width), float(force)))

    def read_gripper(self) -> GripperMeasurement:
        try:
            while self._conn.poll(0):
                kind, value = self._conn.recv()
                if kind == "state":
                    self._latest = value
        except (EOFError, OSError):  # the child ended: the last state stands
            pass
        return self._latest

    def close(self, timeout: float = 3.0) -> None:
        """Stops the child (a move under way finishes first, up to `timeout` s)."""
        try:
            self._conn.send(("close",))
        except (OSError, ValueError):
            pass
        self._process.join(timeout)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout)
        self._conn.close()


class _FrankaHandBackend:
    """What the three libfranka backends share: the hand through a GripperWorker (`_hand`),
    and closing it before the arm's own `_stop_arm`."""

    _hand: object

    def command_gripper(self, width: float, force: float) -> None:
        self._hand.command_gripper(width, force)

    def read_gripper(self) -> GripperMeasurement:
        return self._hand.read_gripper()

    def _stop_arm(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        self._hand.close()
        self._stop_arm()


class FrankyBackend(_FrankaHandBackend):
    rate_hz = 1000.0

    def __init__(self, robot_ip: str, dynamics_factor: float = 0.2):
        franky = import_backend("franky")
        self._franky = franky
        self._robot = franky.Robot(robot_ip, realtime_config=franky.RealtimeConfig.Ignore)
        self._robot.recover_from_errors()
        self._robot.relative_dynamics_factor = dynamics_factor
        gripper = franky.Gripper(robot_ip)
        self._hand = franka_hand(gripper, lambda: gripper.state)
        self._sent: np.ndarray | None = None

    def read(self) -> ArmMeasurement:
        return franka_measurement(self._robot.state)

    def command_positions(self, q: np.ndarray) -> None:
        if self._sent is None or not np.array_equal(q, self._sent):
            self._robot.move(self._franky.JointMotion([float(x) for x in q]), asynchronous=True)
            self._sent = np.array(q, float)

    def _stop_arm(self) -> None:
        self._robot.stop()


class PylibfrankaBackend(_FrankaHandBackend):
    rate_hz = 1000.0  # read() blocks until the robot's next 1 ms cycle

    def __init__(self, robot_ip: str):
        lib = import_backend("pylibfranka")
        self._lib = lib
        self._robot = lib.Robot(robot_ip, lib.RealtimeConfig.kIgnore)
        q0 = np.array(self._robot.read_once().q, float)
        self._limiter = RateLimiter(q0, VELOCITY_FRACTION * PANDA_V_MAX, ACCELERATION_FRACTION * PANDA_A_MAX)
        # pylibfranka names this enum's members without libfranka's k prefix (JointImpedance), unlike
        # RealtimeConfig.kIgnore
        self._control = self._robot.start_joint_position_control(lib.ControllerMode.JointImpedance)
        self._hand = HandProcess("pylibfranka", robot_ip)

    def read(self) -> ArmMeasurement:
        state, _ = self._control.readOnce()
        return franka_measurement(state)

    def command_positions(self, q: np.ndarray) -> None:
        self._control.writeOnce(self._lib.JointPositions([float(x) for x in self._limiter.step(q)]))

    def _stop_arm(self) -> None:
        self._robot.stop()


class PandaPythonBackend(_FrankaHandBackend):
    rate_hz = 1000.0

    def __init__(self, robot_ip: str):
        panda_py = import_backend("panda-python")
        controllers = importlib.import_module("panda_py.controllers")
        libfranka = importlib.import_module("panda_py.libfranka")
        self._panda = panda_py.Panda(robot_ip, realtime_config=libfranka.RealtimeConfig.kIgnore)
        self._controller = controllers.JointPosition()
        self._panda.start_controller(self._controller)
        gripper = libfranka.Gripper(robot_ip)
        self._hand = franka_hand(gripper, gripper.read_once)

    def read(self) -> ArmMeasurement:
        return franka_measurement(self._panda.get_state())

    def command_positions(self, q: np.ndarray) -> None:
        self._controller.set_control(np.asarray(q, float), np.zeros(7))

    def _stop_arm(self) -> None:
        self._panda.stop_controller()


PANDA_BACKENDS = {"franky": FrankyBackend, "pylibfranka": PylibfrankaBackend, "panda-python": PandaPythonBackend}


def open_panda_backend(backend: str, robot_ip: str):
    """Connects to the arm at robot_ip through the named binding (DriverError if not installed)."""
    return PANDA_BACKENDS[backend](robot_ip)
