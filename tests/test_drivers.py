"""The driver bridges with fake vendor backends: drake-franka-driver's rules (expiry, control
mode, hold), the status they publish, the grippers, a round trip with the hardware station over
memq://; each vendor backend against a peer: the Kortex backend against a fake kortex_api
(tests/fake_kortex), the RealSense bridge on a recording made with librealsense's
software_device, and the franky and pylibfranka backends against franky-sim (.venv-franky)."""

from __future__ import annotations

import importlib
import json
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from drake import (lcmt_jaco_command, lcmt_jaco_status, lcmt_panda_command, lcmt_panda_status,
                   lcmt_schunk_wsg_command, lcmt_schunk_wsg_status)
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem

from graspdiagram.cli import main
from graspdiagram.commands.driver import main as driver_main
from graspdiagram.drivers.backends import ArmMeasurement, GripperMeasurement
from graspdiagram.drivers.franka import FRANKA_BACKENDS, PANDA_BACKENDS
from graspdiagram.drivers.gen3 import GEN3_SPEED_LIMITS, Gen3Bridge
from graspdiagram.drivers.kortex import STROKE, KortexBackend, wrap
from graspdiagram.drivers.panda import POSITION_MODE, PandaBridge
from graspdiagram.drivers.rate_limit import RateLimiter
from graspdiagram.errors import DriverError
from graspdiagram.scenario import Scenario, without_cameras
from graspdiagram.station import ports
from graspdiagram.station.arms import arm_spec
from graspdiagram.station.hardware.camera import add_lcm_camera
from graspdiagram.station.hardware.clock import SimulationClock
from graspdiagram.station.hardware.panda import position_command
from graspdiagram.station.hardware.station import HardwareStation

NOW = 1_766_000_000.0  # s, a fixed wall clock for the unit tests
HOME = np.array(arm_spec("panda").home_q, float)


class FakeArm:
    """A vendor backend: records commands, reports measured states it is fed, and (with
    `track`) moves toward the commanded positions or at the commanded speeds each read."""

    rate_hz = 500.0

    def __init__(self, q0, track: bool = False, dt: float = 0.002, speed: float = 1.0):
        self.q = np.array(q0, float)
        self.v = np.zeros(7)
        self.tau = np.linspace(-3.0, 3.0, 7)
        self.track, self.dt, self.speed = track, dt, speed
        self.positions, self.velocities, self.gripper_commands = [], [], []
        self.width = 0.08

    def read(self) -> ArmMeasurement:
        if self.track and self.positions:
            step = np.clip(self.positions[-1] - self.q, -self.speed * self.dt, self.speed * self.dt)
            self.v = step / self.dt
            self.q = self.q + step
        if self.track and self.velocities:
            self.v = self.velocities[-1]
            self.q = self.q + self.v * self.dt
        return ArmMeasurement(q=self.q.copy(), v=self.v.copy(), tau=self.tau.copy(), tau_external=0.1 * self.tau,
                              robot_mode=lcmt_panda_status.kMove, robot_utime=1234)

    def command_positions(self, q):
        self.positions.append(np.array(q, float))

    def command_velocities(self, v):
        self.velocities.append(np.array(v, float))

    def command_gripper(self, width, force):
        self.gripper_commands.append((width, force))
        self.width = width

    def read_gripper(self) -> GripperMeasurement:
        return GripperMeasurement(self.width, 0.0, 5.0)

    def close(self):
        pass


class Inbox:
    def __init__(self, lcm, channel, lcm_type):
        self.messages = []
        lcm.Subscribe(channel, lambda data: self.messages.append(lcm_type.decode(data)))


def panda_command(q, utime, mode=POSITION_MODE) -> lcmt_panda_command:
    message = position_command(q)
    message.utime, message.control_mode_expected = int(utime), mode
    return message


def bridge_with(arm: FakeArm, clock=lambda: NOW):
    lcm = DrakeLcm("memq://")
    return lcm, PandaBridge(lcm, arm, clock=clock)


def test_a_fresh_position_command_is_sent_to_the_arm():
    arm = FakeArm(HOME)
    lcm, bridge = bridge_with(arm)
    q = HOME + 0.01
    lcm.Publish("PANDA_COMMAND", panda_command(q, (NOW - 0.05) * 1e6).encode())
    lcm.HandleSubscriptions(0)
    bridge.tick()
    assert np.allclose(arm.positions[-1], q) and bridge.condition.text == "running"


def test_a_command_stamped_0_2_s_ago_is_not_executed_and_the_arm_holds():
    arm = FakeArm(HOME)
    lcm, bridge = bridge_with(arm)
    lcm.Publish("PANDA_COMMAND", panda_command(HOME + 0.3, (NOW - 0.2) * 1e6).encode())
    lcm.HandleSubscriptions(0)
    bridge.tick()
    assert np.allclose(arm.positions[-1], HOME)  # held where it was measured
    assert bridge.condition.text == "holding: stale command" and "0.200 s old" in bridge.condition.detail


def test_a_command_for_another_control_mode_is_refused(caplog):
    arm = FakeArm(HOME)
    lcm, bridge = bridge_with(arm)
    lcm.Publish("PANDA_COMMAND", panda_command(HOME + 0.3, NOW * 1e6, lcmt_panda_status.CONTROL_MODE_VELOCITY).encode())
    lcm.HandleSubscriptions(0)
    with caplog.at_level(logging.ERROR, logger="graspdiagram.drivers"):
        bridge.tick()
        bridge.tick()
    assert all(np.allclose(q, HOME) for q in arm.positions)
    assert bridge.condition.text == "holding: refused a command"
    refusals = [r for r in caplog.records if "refused" in r.getMessage()]
    assert len(refusals) == 1 and "control mode 2" in refusals[0].getMessage()  # logged once, not every cycle


def test_status_carries_the_measured_state_and_the_mode_it_runs():
    arm = FakeArm(HOME)
    arm.v = np.full(7, 0.25)
    lcm, bridge = bridge_with(arm)
    status = Inbox(lcm, "PANDA_STATUS", lcmt_panda_status)
    bridge.tick()
    lcm.HandleSubscriptions(0)
    message = status.messages[-1]
    assert message.utime == int(NOW * 1e6) and message.num_joints == 7
    assert np.allclose(message.joint_position, HOME) and np.allclose(message.joint_velocity, 0.25)
    assert np.allclose(message.joint_torque, arm.tau) and np.allclose(message.joint_torque_external, 0.1 * arm.tau)
    assert np.allclose(message.joint_position_desired, HOME)  # holding: no command yet
    assert message.control_mode == POSITION_MODE and message.robot_mode == lcmt_panda_status.kMove
    assert message.robot_utime == 1234


def test_stale_commands_hold_the_joints_measured_when_the_hold_began():
    now = [NOW]
    arm = FakeArm(HOME, track=True, speed=0.5)
    lcm, bridge = bridge_with(arm, clock=lambda: now[0])
    target = HOME + 0.2
    lcm.Publish("PANDA_COMMAND", panda_command(target, now[0] * 1e6).encode())
    lcm.HandleSubscriptions(0)
    for _ in range(20):
        bridge.tick()
        now[0] += 0.002
    assert np.allclose(arm.positions[-1], target)
    now[0] += 0.1  # no new command: the last one expires
    bridge.tick()
    held = arm.positions[-1]
    assert not np.allclose(held, target) and np.allclose(held, arm.q, atol=0.0011)  # where the arm was
    arm.q = arm.q + 0.01  # the arm sags: the hold does not follow it
    bridge.tick()
    assert np.allclose(arm.positions[-1], held)
    lcm.Publish("PANDA_COMMAND", panda_command(target, now[0] * 1e6).encode())  # commands resume
    lcm.HandleSubscriptions(0)
    bridge.tick()
    assert np.allclose(arm.positions[-1], target)


def test_the_hand_command_reaches_the_backend_once_and_its_state_comes_back():
    arm = FakeArm(HOME)
    lcm, bridge = bridge_with(arm)
    hand_status = Inbox(lcm, "PANDA_HAND_STATUS", lcmt_schunk_wsg_status)
    command = lcmt_schunk_wsg_command()
    command.target_position_mm, command.force = 20.0, 30.0
    for _ in range(3):  # the station repeats its command
        lcm.Publish("PANDA_HAND_COMMAND", command.encode())
        lcm.HandleSubscriptions(0)
        bridge.tick()
    assert arm.gripper_commands == [(pytest.approx(0.02), 30.0)]
    lcm.HandleSubscriptions(0)
    status = hand_status.messages[-1]
    assert status.actual_position_mm == pytest.approx(20.0) and status.actual_force == 5.0
    assert status.utime == int(NOW * 1e6)


def gen3_command(v, utime) -> lcmt_jaco_command:
    message = lcmt_jaco_command()
    message.utime, message.num_joints = int(utime), 7
    message.joint_position, message.joint_velocity = [0.0] * 7, [float(x) for x in v]
    message.num_fingers, message.finger_position, message.finger_velocity = 0, [], []
    return message


def test_gen3_sends_fresh_speeds_clipped_and_zero_on_stale_ones():
    now = [NOW]
    arm = FakeArm(np.zeros(7))
    lcm = DrakeLcm("memq://")
    bridge = Gen3Bridge(lcm, arm, clock=lambda: now[0])
    status = Inbox(lcm, "KINOVA_GEN3_STATUS", lcmt_jaco_status)
    bridge.tick()
    assert np.all(arm.velocities[-1] == 0.0) and bridge.condition.text == "zero speed: no command yet"
    v = np.array([0.1, -0.2, 5.0, 0.0, -5.0, 0.3, 0.0])
    lcm.Publish("KINOVA_GEN3_COMMAND", gen3_command(v, now[0] * 1e6).encode())
    lcm.HandleSubscriptions(0)
    bridge.tick()
    expected = np.clip(v, -np.array(GEN3_SPEED_LIMITS), GEN3_SPEED_LIMITS)
    assert np.allclose(arm.velocities[-1], expected) and expected[2] == 1.39
    now[0] += 0.15
    bridge.tick()
    assert np.all(arm.velocities[-1] == 0.0) and bridge.condition.text == "zero speed: stale command"
    lcm.HandleSubscriptions(0)
    assert np.allclose(status.messages[-1].joint_position, arm.q) and np.allclose(status.messages[-1].joint_torque, arm.tau)
    assert status.messages[-1].utime == int(now[0] * 1e6)


def test_the_rate_limiter_reaches_the_target_within_its_limits_without_overshoot():
    v_max, a_max = np.full(7, 1.0), np.full(7, 5.0)
    limiter = RateLimiter(np.zeros(7), v_max, a_max)
    target = np.array([0.5, -0.3, 0.0, 0.01, 1.0, -1.0, 0.2])
    qs = np.array([limiter.step(target) for _ in range(2000)])
    v = np.diff(np.vstack([np.zeros(7), qs]), axis=0) / 0.001
    assert np.allclose(qs[-1], target, atol=1e-6)
    assert np.all(np.abs(v) <= v_max + 1e-9) and np.all(np.abs(np.diff(v, axis=0)) <= a_max * 0.001 + 1e-6)
    assert np.all(np.sign(target) * (qs - target) <= 1e-6)  # never beyond the target


@pytest.mark.parametrize("backend, package", [("franky", "franky-control"), ("pylibfranka", "pylibfranka"),
                                              ("panda-python", "panda-python")])
def test_a_backend_that_is_not_installed_names_its_package(backend, package, capsys):
    assert main(["driver", "panda", "--robot-ip", "127.0.0.1", "--backend", backend, "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert f"pip install {package}" in err and "cannot share one process" in err


def test_the_gen3_bridge_without_kortex_says_how_to_install_it(capsys):
    assert driver_main(["gen3", "--ip", "127.0.0.1", "--duration", "0.1"]) == 2  # the lean entry point
    err = capsys.readouterr().err
    assert "kortex_api" in err and "protobuf 3.20" in err and "venv" in err


# -- the Gen3 bridge's Kortex backend against a fake kortex_api (Kinova's wheel is not on PyPI) --

FAKE_KORTEX = Path(__file__).resolve().parent / "fake_kortex"
GEN3_IP = "127.0.0.9"  # the fake opens no socket; a loopback address all the same


@pytest.fixture
def fake_arm(monkeypatch):
    """kortex_api importable from tests/fake_kortex for one test; its fake arm (kortex_api._fake)."""
    monkeypatch.syspath_prepend(str(FAKE_KORTEX))
    arm = importlib.import_module("kortex_api._fake").reset(users={("operator", "s3cret")})
    yield arm
    for name in [m for m in sys.modules if m == "kortex_api" or m.startswith("kortex_api.")]:
        del sys.modules[name]  # the next test sees no kortex_api again


def wsg_command(width_mm, force) -> lcmt_schunk_wsg_command:
    message = lcmt_schunk_wsg_command()
    message.target_position_mm, message.force = float(width_mm), float(force)
    return message


def test_the_gen3_bridge_drives_kortex_through_lcm(fake_arm):
    backend = KortexBackend(GEN3_IP, "operator", "s3cret")
    # two sessions with the credentials: Base over TCP 10000, BaseCyclic over UDP 10001
    assert fake_arm.called("TCPTransport.connect") == [{"ip": GEN3_IP, "port": 10000}]
    assert fake_arm.called("UDPTransport.connect") == [{"ip": GEN3_IP, "port": 10001}]
    assert [r["error_callback"] for r in fake_arm.called("RouterClient")] == ["RouterClient.basicErrorCallback"] * 2
    sessions = fake_arm.called("SessionManager.CreateSession")
    assert [(c["transport"], c["username"], c["password"]) for c in sessions] == [
        ("TCP", "operator", "s3cret"), ("UDP", "operator", "s3cret")]
    assert all(c["session_inactivity_timeout"] == 60000 and c["connection_inactivity_timeout"] == 2000
               for c in sessions)
    assert fake_arm.called("BaseClient") == [{"transport": "TCP"}]
    assert fake_arm.called("BaseCyclicClient") == [{"transport": "UDP"}]
    assert fake_arm.called("BaseClient.SetServoingMode")[0]["request"] == {"servoing_mode": 2}  # SINGLE_LEVEL

    now = [NOW]
    lcm = DrakeLcm("memq://")
    bridge = Gen3Bridge(lcm, backend, clock=lambda: now[0])
    status = Inbox(lcm, "KINOVA_GEN3_STATUS", lcmt_jaco_status)
    gripper_status = Inbox(lcm, "ROBOTIQ_2F85_STATUS", lcmt_schunk_wsg_status)
    bridge.tick()
    lcm.HandleSubscriptions(0)
    # BaseCyclic feedback into lcmt_jaco_status: degrees (0-360) -> radians in [-pi, pi), torques as measured
    q0 = wrap(np.radians(fake_arm.position_deg))
    assert np.allclose(status.messages[-1].joint_position, q0) and q0[3] == pytest.approx(np.radians(230.0 - 360.0))
    assert np.allclose(status.messages[-1].joint_torque, fake_arm.torque)
    assert status.messages[-1].utime == int(NOW * 1e6)
    assert fake_arm.called("BaseClient.SendJointSpeedsCommand") == [] and fake_arm.called("BaseClient.Stop") == []

    # a fresh command: joint speeds in deg/s, ids 0-6, within the Gen3's limits; the arm moves
    v = np.array([0.1, -0.2, 5.0, 0.0, -5.0, 0.3, 0.0])
    lcm.Publish("KINOVA_GEN3_COMMAND", gen3_command(v, now[0] * 1e6).encode())
    lcm.HandleSubscriptions(0)
    bridge.tick()
    sent = fake_arm.called("BaseClient.SendJointSpeedsCommand")[-1]
    assert sent["transport"] == "TCP"
    speeds = sent["request"]["joint_speeds"]
    assert [s["joint_identifier"] for s in speeds] == list(range(7)) and all(s["duration"] == 0 for s in speeds)
    expected = np.clip(v, -np.array(GEN3_SPEED_LIMITS), GEN3_SPEED_LIMITS)
    assert np.allclose([s["value"] for s in speeds], np.degrees(expected))
    for _ in range(5):
        bridge.tick()  # the command is still fresh: the same speeds each tick
        now[0] += 0.01
    lcm.HandleSubscriptions(0)
    assert len(fake_arm.called("BaseClient.SendJointSpeedsCommand")) == 6
    moved = np.array(status.messages[-1].joint_position) - q0
    assert np.allclose(moved, expected * 0.01 * 5, atol=1e-9)  # 5 feedback steps of 10 ms at those speeds
    assert np.allclose(status.messages[-1].joint_velocity, expected)

    # the command goes stale: one Stop (zero speed), then nothing more is sent
    now[0] += 0.15
    for _ in range(3):
        bridge.tick()
    assert bridge.condition.text == "zero speed: stale command"
    assert len(fake_arm.called("BaseClient.Stop")) == 1
    assert len(fake_arm.called("BaseClient.SendJointSpeedsCommand")) == 6
    assert fake_arm.speed_deg == [0.0] * 7

    # the 2F-85: one position command (a 0-1 closing fraction), its feedback back as a width
    for _ in range(10):
        lcm.Publish("ROBOTIQ_2F85_COMMAND", wsg_command(20.0, 30.0).encode())  # the station repeats it
        lcm.HandleSubscriptions(0)
        now[0] += 0.02
        bridge.tick()
    lcm.HandleSubscriptions(0)
    [grip] = fake_arm.called("BaseClient.SendGripperCommand")
    finger = grip["request"]["gripper"]["finger"]
    assert grip["request"]["mode"] == 3 and [f["finger_identifier"] for f in finger] == [1]  # GRIPPER_POSITION
    assert finger[0]["value"] == pytest.approx(1.0 - 0.020 / STROKE)
    assert gripper_status.messages[-1].actual_position_mm == pytest.approx(20.0, abs=0.01)

    backend.close()
    backend.close()  # a second close does nothing
    tail = fake_arm.names()[-5:]
    assert tail == ["BaseClient.Stop", "SessionManager.CloseSession", "SessionManager.CloseSession",
                    "TCPTransport.disconnect", "UDPTransport.disconnect"]
    assert fake_arm.sessions == {}
    assert [c["timeout_ms"] for c in fake_arm.called("SessionManager.CloseSession")] == [1000, 1000]


def test_a_kortex_error_stops_the_gen3_and_says_which_call_failed(fake_arm, caplog):
    from kortex_api.autogen.messages import Errors_pb2
    from kortex_api.Exceptions.KServerException import KServerException

    backend = KortexBackend(GEN3_IP, "operator", "s3cret")
    lcm = DrakeLcm("memq://")
    bridge = Gen3Bridge(lcm, backend, clock=lambda: NOW)
    lcm.Publish("KINOVA_GEN3_COMMAND", gen3_command(np.full(7, 0.2), NOW * 1e6).encode())
    lcm.HandleSubscriptions(0)
    bridge.tick()
    assert fake_arm.speed_deg == pytest.approx([np.degrees(0.2)] * 7)
    # the arm refuses a gripper command: logged, the arm goes on (as with the Franka Hand)
    refusal = KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.INVALID_PARAM, "no gripper on the tool port")
    fake_arm.fail_on("BaseClient.SendGripperCommand", refusal)
    lcm.Publish("ROBOTIQ_2F85_COMMAND", wsg_command(10.0, 20.0).encode())
    lcm.HandleSubscriptions(0)
    with caplog.at_level(logging.ERROR, logger="graspdiagram.drivers"):
        bridge.tick()
    assert any("gripper command" in r.getMessage() and "INVALID_PARAM" in r.getMessage() for r in caplog.records)
    assert bridge.condition.text == "running"
    # the arm faults mid-motion: the joint speed command raises, the bridge stops the arm and says why
    fake_arm.fail_on("BaseClient.SendJointSpeedsCommand",
                     KServerException(Errors_pb2.ERROR_DEVICE, Errors_pb2.ROBOT_IN_FAULT, "actuator 3 in fault"))
    stops = len(fake_arm.called("BaseClient.Stop"))
    with pytest.raises(DriverError) as err:
        bridge.tick()
    problem = err.value.problem
    assert "Base.SendJointSpeedsCommand" in problem and "actuator 3 in fault" in problem
    assert "error code 3, sub-code 22" in problem and "the arm was sent Stop" in problem
    assert "Web App" in err.value.fix
    assert len(fake_arm.called("BaseClient.Stop")) == stops + 1 and fake_arm.speed_deg == [0.0] * 7
    backend.close()
    assert fake_arm.sessions == {} and fake_arm.names()[-2:] == ["TCPTransport.disconnect", "UDPTransport.disconnect"]


def test_driver_gen3_ends_with_a_clear_error_when_the_session_drops(fake_arm, capsys):
    fake_arm.drop_sessions(after_refreshes=5)
    code = driver_main(["gen3", "--ip", GEN3_IP, "--username", "operator", "--password", "s3cret",
                        "--lcm-url", "memq://", "--duration", "2"])
    err = capsys.readouterr().err
    assert code == 2
    assert "error: the Gen3's Kortex call BaseCyclic.RefreshFeedback failed" in err and "INVALID_SESSION" in err
    assert "Stop failed too" in err and "fix:" in err  # a lapsed session refuses the Stop as well
    assert fake_arm.refreshes == 6  # 1 at opening, 4 in the loop, the one that failed: the loop ended there
    names = fake_arm.names()
    assert names[-2:] == ["TCPTransport.disconnect", "UDPTransport.disconnect"]  # closed what could be closed
    assert names.count("SessionManager.CloseSession") == 2


def test_driver_gen3_runs_and_closes_against_the_fake_arm(fake_arm, capsys):
    assert driver_main(["gen3", "--ip", GEN3_IP, "--username", "operator", "--password", "s3cret",
                        "--lcm-url", "memq://", "--duration", "0.2"]) == 0
    out = capsys.readouterr().out
    cycles = int(re.search(r"stopped after (\d+) cycles", out).group(1))
    assert 5 <= cycles <= 21 and fake_arm.refreshes == cycles + 1  # 100 Hz for 0.2 s, plus the opening read
    assert fake_arm.called("BaseClient.SendJointSpeedsCommand") == []  # no command came: zero speed
    assert fake_arm.sessions == {} and fake_arm.names()[-1] == "UDPTransport.disconnect"


def test_wrong_kortex_credentials_give_a_clear_error_and_leave_nothing_open(fake_arm):
    with pytest.raises(DriverError) as err:
        KortexBackend(GEN3_IP, "operator", "wrong")
    assert f"Kortex session with the Gen3 at {GEN3_IP} as 'operator'" in err.value.problem
    assert "INVALID_PASSWORD" in err.value.problem and "--password" in err.value.fix
    assert fake_arm.sessions == {} and fake_arm.names()[-1] == "TCPTransport.disconnect"
    assert fake_arm.called("UDPTransport.connect") == []  # it stopped at the first refusal


class BridgeTicker(LeafSystem):
    """Ticks a bridge every `period` of simulated time (the bridge's loop, in one process).
    `now()`, the bridge's clock, is the simulation clock at the tick (SIMULATION_EPOCH +
    simulated time), the clock the station runs on here: both sides stamp and judge expiry in
    simulated seconds, so the round trip keeps the real limits however slowly this machine
    runs the simulation."""

    def __init__(self, period: float, clock: SimulationClock):
        super().__init__()
        self.bridge, self._clock, self._now = None, clock, None
        self.DeclarePeriodicPublishEvent(period, 0.0, self._tick)

    def now(self) -> float:
        assert self._now is not None, "the bridge's clock read outside a tick"
        return self._now

    def _tick(self, context) -> None:
        self._now = self._clock.now(context)
        self.bridge.tick()


@pytest.mark.parametrize("arm_name", ["panda", "gen3"])
def test_round_trip_the_station_follows_the_fake_robot(arm_name, caplog):
    caplog.set_level(logging.INFO, logger="graspdiagram")
    scenario = without_cameras(Scenario(arm=arm_name))
    q0 = np.array(arm_spec(arm_name).home_q, float)
    lcm = DrakeLcm("memq://")
    arm = FakeArm(q0, track=True, dt=0.002, speed=1.0)
    clock = SimulationClock()  # the station's and the bridge's: the real limits, in simulated seconds
    ticker = BridgeTicker(arm.dt, clock)
    ticker.bridge = bridge = (PandaBridge if arm_name == "panda" else Gen3Bridge)(lcm, arm, clock=ticker.now)
    builder = DiagramBuilder()
    station = builder.AddSystem(HardwareStation(scenario, lcm=lcm, clock=clock))
    builder.AddSystem(ticker)
    simulator = Simulator(builder.Build())
    context = station.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    simulator.AdvanceTo(0.2)
    assert station.GetOutputPort(ports.FAULT).Eval(context) == ""
    X0 = RigidTransform(station.GetOutputPort(ports.EE_POSE).Eval(context))
    target = RigidTransform(X0.rotation(), X0.translation() + [0.05, 0.04, -0.05])
    station.GetInputPort(ports.EE_POSE_COMMAND).FixValue(context, target)
    station.GetInputPort(ports.GRIPPER_COMMAND).FixValue(context, [0.01, 25.0])
    simulator.AdvanceTo(2.0)
    assert np.linalg.norm(arm.q - q0) > 0.05  # the fake robot moved
    state = station.GetOutputPort(ports.ARM_STATE).Eval(context)
    assert np.allclose(state[:7], arm.q, atol=2 * arm.speed * arm.dt)  # the robot's state, a cycle or two old
    X = station.GetOutputPort(ports.EE_POSE).Eval(context)
    assert np.linalg.norm(X.translation() - target.translation()) < 0.003
    assert arm.gripper_commands[-1] == (pytest.approx(0.01), 25.0)
    assert station.GetOutputPort(ports.GRIPPER_STATE).Eval(context)[0] == pytest.approx(0.01)
    assert station.GetOutputPort(ports.FAULT).Eval(context) == ""
    assert bridge.condition.text == "running"  # it ran the station's commands, fresh by its clock
    assert "stale command" not in caplog.text, caplog.text  # and never held one as expired


# -- RealSense, on a recording made with librealsense's software_device ----------------------

W, H, FPS, FRAMES = 64, 48, 30, 6


def record_software_device(rs, path, frames):
    """Writes `frames` [(rgb HxWx3, depth_mm HxW)] to a librealsense recording (.db3)."""
    device = rs.software_device()
    depth_sensor, color_sensor = device.add_sensor("Depth"), device.add_sensor("Color")
    intrinsics = rs.intrinsics()
    intrinsics.width, intrinsics.height, intrinsics.ppx, intrinsics.ppy = W, H, W / 2, H / 2
    intrinsics.fx = intrinsics.fy = 50.0
    intrinsics.model, intrinsics.coeffs = rs.distortion.none, [0.0] * 5

    def stream(kind, uid, fmt, bpp):
        s = rs.video_stream()
        s.type, s.index, s.uid, s.width, s.height, s.fps, s.bpp, s.fmt = kind, 0, uid, W, H, FPS, bpp, fmt
        s.intrinsics = intrinsics
        return s

    depth_profile = depth_sensor.add_video_stream(stream(rs.stream.depth, 0, rs.format.z16, 2), True)
    color_profile = color_sensor.add_video_stream(stream(rs.stream.color, 1, rs.format.rgb8, 3), True)
    depth_sensor.add_read_only_option(rs.option.depth_units, 0.001)
    identity = rs.extrinsics()
    identity.rotation, identity.translation = [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0]
    depth_profile.register_extrinsics_to(color_profile, identity)
    recorder = rs.recorder(str(path), device)
    queue = rs.frame_queue(50)
    sensors = ((depth_sensor, depth_profile, 2), (color_sensor, color_profile, 3))
    for sensor, profile, _ in sensors:
        sensor.open(profile)
        sensor.start(queue)
    for i, (color, depth) in enumerate(frames):
        for (sensor, profile, bpp), image in zip(sensors, (depth, color)):
            frame = rs.software_video_frame()
            frame.pixels, frame.bpp, frame.stride = image, bpp, W * bpp
            frame.timestamp, frame.domain, frame.frame_number = (i + 1) * 1000.0 / FPS, rs.timestamp_domain.hardware_clock, i
            frame.profile = profile.as_video_stream_profile()
            if bpp == 2:
                frame.depth_units = 0.001
            sensor.on_video_frame(frame)
    for sensor, _, _ in sensors:
        sensor.stop()
        sensor.close()
    del recorder  # writes the file


def test_the_realsense_bridge_plays_a_recording_into_the_station_camera(tmp_path):
    rs = pytest.importorskip("pyrealsense2", reason="pyrealsense2 is not installed (pip install 'pyrealsense2==2.59.*')")
    from graspdiagram.drivers.realsense import RealSenseBridge, RealSenseSource

    rng = np.random.default_rng(0)
    recorded = []
    for i in range(FRAMES):
        color = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
        depth = np.full((H, W), 400 + 25 * i, np.uint16)
        depth[:, : W // 4] = 0  # no depth there
        recorded.append((color, depth))
    path = tmp_path / "wrist.db3"
    record_software_device(rs, path, recorded)

    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    builder.AddSystem(LcmInterfaceSystem(lcm))
    camera = add_lcm_camera(builder, lcm, "wrist", "DRAKE_RGBD_CAMERA_IMAGES_wrist", 1.0)
    builder.ExportOutput(camera.color, "color")
    builder.ExportOutput(camera.depth, "depth")
    simulator = Simulator(builder.Build())
    context = simulator.get_context()
    stamps = iter(range(1_000_000, 2_000_000, 1000))
    bridge = RealSenseBridge(lcm, RealSenseSource(W, H, FPS, playback=path, timeout_ms=500),
                             "DRAKE_RGBD_CAMERA_IMAGES_wrist", W, H, clock=lambda: next(stamps))
    matched = 0
    t = 0.0
    while bridge.tick():
        t += 0.01
        simulator.AdvanceTo(t)
        color = simulator.get_system().GetOutputPort("color").Eval(context)
        depth = simulator.get_system().GetOutputPort("depth").Eval(context)
        assert (color.width(), color.height()) == (W, H)
        rgb = color.data[..., :3]
        same = [i for i, (c, _) in enumerate(recorded) if np.array_equal(c, rgb)]
        assert len(same) == 1  # a recorded colour frame, bit for bit
        assert np.all(color.data[..., 3] == 255)
        metres = depth.data[..., 0]
        assert np.all(metres[:, : W // 4 - 2] == 0.0)  # no depth stays no depth (align may move the edge a pixel)
        seen = metres[:, W // 4 + 2:]
        values = [v for v in np.unique(seen) if v != 0.0]  # align leaves a few holes (0) where pixels round apart
        assert len(values) == 1 and np.mean(seen == values[0]) > 0.9
        assert any(abs(values[0] - d[0, -1] / 1000.0) < 1e-6 for _, d in recorded)  # millimetres -> metres
        matched += 1
    assert matched >= FRAMES - 1 and bridge.frames_sent == matched


def test_driver_realsense_plays_a_recording_from_the_command_line(tmp_path, capsys):
    rs = pytest.importorskip("pyrealsense2", reason="pyrealsense2 is not installed (pip install 'pyrealsense2==2.59.*')")
    frames = [(np.full((H, W, 3), 10 * i, np.uint8), np.full((H, W), 500, np.uint16)) for i in range(3)]
    path = tmp_path / "wrist.db3"
    record_software_device(rs, path, frames)
    assert main(["driver", "realsense", "--playback", str(path), "--width", str(W), "--height", str(H),
                 "--fps", str(FPS), "--lcm-url", "memq://"]) == 0
    out = capsys.readouterr().out
    assert "on DRAKE_RGBD_CAMERA_IMAGES_wrist" in out
    assert re.search(r"sent [34] frames", out)  # librealsense's syncer may pair one frame twice


# -- the Panda bridge against franky-sim, a Franka protocol server this project did not write --

ROOT = Path(__file__).resolve().parent.parent
# franky-sim, franky-control, pylibfranka and drake, apart from the project's environment (`make test-extras`)
FRANKY_PYTHON = Path(os.environ.get("GRASPDIAGRAM_FRANKY_PYTHON") or ROOT / ".venv-franky" / "bin" / "python")
FRANKY_REASON = (f"no Python with franky-sim at {FRANKY_PYTHON}: `make test-extras` builds .venv-franky "
                 "(franky-sim, franky-control, pylibfranka, drake==1.51.1), or set GRASPDIAGRAM_FRANKY_PYTHON to one")


def franky_python_has(module: str) -> bool:
    check = f"import importlib.util, sys; sys.exit(importlib.util.find_spec({module!r}) is None)"
    return subprocess.run([str(FRANKY_PYTHON), "-c", check], capture_output=True, timeout=60).returncode == 0


# each backend on its own loopback address (franky-sim's ports are fixed: 1337 arm, 1338 hand)
@pytest.mark.parametrize("backend, package, host", [("franky", "franky-control", "127.0.0.7"),
                                                    ("pylibfranka", "pylibfranka", "127.0.0.6")])
def test_the_panda_bridge_moves_franky_sim_through_lcm_and_holds_on_stale_commands(backend, package, host):
    if not FRANKY_PYTHON.is_file():
        pytest.skip(FRANKY_REASON)
    module = FRANKA_BACKENDS[backend][0]
    if not franky_python_has("franky_sim") or not franky_python_has(module):
        pytest.skip(f"{FRANKY_PYTHON} lacks franky-sim or {package}: {FRANKY_REASON}")
    done = subprocess.run([str(FRANKY_PYTHON), str(ROOT / "tests" / "franky_sim_bridge.py"), host, backend],
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["backend"] == PANDA_BACKENDS[backend].__name__
    q0, target = np.array(result["q0"]), np.array(result["target"])
    assert result["hold_condition"] == "holding: no command yet"
    assert result["move_condition"] == "running" and np.allclose(result["desired_moved"], target)
    assert np.max(np.abs(np.array(result["q_moved"]) - target)) < 0.005  # the simulated robot got there
    assert np.max(np.abs(np.array(result["q_moved"]) - q0)) > 0.09
    assert result["control_mode"] == POSITION_MODE
    # no reflex: pylibfranka's joint position control runs throughout (kMove); franky's motion ends at
    # the target (kIdle, kMove while it still settles)
    modes = (lcmt_panda_status.kIdle, lcmt_panda_status.kMove) if backend == "franky" else (lcmt_panda_status.kMove,)
    assert result["robot_mode"] in modes
    # franky paces the loop at 1 kHz; pylibfranka's readOnce waits for franky-sim's next state, which
    # on two shared cores comes at 500-900 Hz. Either way the loop must not stall while the hand moves
    # (pylibfranka's Gripper.move holds the GIL for the whole motion, 0.5 s here: in a thread of the
    # bridge's process that made 125 Hz); a loaded machine alone gives gaps up to about 0.1 s
    assert result["status_rate_hz"] > (500 if backend == "franky" else 300)
    assert result["status_max_gap_s"] < 0.3
    assert abs(result["hand_width_closed"] - 0.02) < 0.002 and abs(result["hand_width_opened"] - 0.07) < 0.002
    # commands stamped 0.2 s ago asked for joint 1 to go 0.3 rad further: not executed, the arm held
    assert result["stale_condition"] == "holding: stale command"
    assert np.max(np.abs(np.array(result["q_after_stale"]) - target)) < 0.01
    assert np.allclose(result["desired_after_stale"], result["q_moved"], atol=0.005)
