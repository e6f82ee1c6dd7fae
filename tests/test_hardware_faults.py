"""Faults on the hardware side: each ends in a hold and a clear error, never motion on stale data."""

import numpy as np
import pytest
from drake import lcmt_image_array, lcmt_jaco_command, lcmt_panda_command, lcmt_panda_status, lcmt_schunk_wsg_status
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from graspdiagram.hwsim.gen3 import JacoVelocityDriver
from graspdiagram.hwsim.panda import PandaDriverRules
from graspdiagram.scenario import HardwareConfig, HardwareLimits, Scenario, without_cameras
from graspdiagram.station import ports
from graspdiagram.station.arms import arm_spec
from graspdiagram.station.hardware.clock import WallClock, utime
from graspdiagram.station.hardware.command_gate import CommandGate
from graspdiagram.station.hardware.watchdog import FaultMonitor, FrameStream, StatusStream
from graspdiagram.station.robot_model import GRASP_FRAME, make_control_plant
from tests.hardware_loop import Loop

POSITION = lcmt_panda_status.CONTROL_MODE_POSITION


class FakeClock:
    """A Clock that stands still until the test moves it (`t`, seconds since the epoch)."""

    def __init__(self, t: float = 1.7e9):
        self.t = t

    def now(self, context) -> float:
        return self.t


def _status(utime_s: float, control_mode=POSITION, robot_mode=lcmt_panda_status.kMove):
    message = lcmt_panda_status()
    message.utime = int(utime_s * 1e6)
    message.control_mode, message.robot_mode = control_mode, robot_mode
    return message


def _gripper(utime_s: float):
    message = lcmt_schunk_wsg_status()
    message.utime = int(utime_s * 1e6)
    return message


def _frame(seq: int):
    message = lcmt_image_array()
    message.header.seq, message.header.utime = seq, seq * 100000
    return message


class Monitor:
    """A FaultMonitor alone in a Simulator, its inputs fixed, on a fake clock."""

    def __init__(self, camera: bool = True):
        self.clock = FakeClock()
        frames = [FrameStream("wrist_camera", "CAM", lcmt_image_array(), 0.5)] if camera else []
        self.system = FaultMonitor([StatusStream("arm_status", "PANDA_STATUS", lcmt_panda_status(), 0.05, POSITION),
                                    StatusStream("gripper_status", "PANDA_HAND_STATUS", lcmt_schunk_wsg_status(), 0.5)],
                                   frames, 0.005, self.clock)
        self.simulator = Simulator(self.system)
        self.context = self.simulator.get_mutable_context()
        self.seq = 0
        self.feed()
        self.simulator.Initialize()

    def feed(self, arm_age: float = 0.0, gripper_age: float = 0.0, new_frame: bool = True, **status):
        self.system.GetInputPort("arm_status").FixValue(self.context, _status(self.clock.t - arm_age, **status))
        self.system.GetInputPort("gripper_status").FixValue(self.context, _gripper(self.clock.t - gripper_age))
        if self.system.HasInputPort("wrist_camera"):
            self.seq += bool(new_frame)
            self.system.GetInputPort("wrist_camera").FixValue(self.context, _frame(self.seq))

    def step(self, seconds: float = 0.01, **feed):
        self.clock.t += seconds
        self.feed(**feed)
        self.simulator.AdvanceTo(self.context.get_time() + seconds)

    def reset(self, value: float):
        self.system.GetInputPort(ports.FAULT_RESET).FixValue(self.context, [value])

    @property
    def fault(self) -> str:
        return self.system.GetOutputPort(ports.FAULT).Eval(self.context)

    @property
    def holding(self) -> bool:
        return self.system.GetOutputPort("holding").Eval(self.context)


def test_fresh_streams_run_and_a_first_message_is_awaited_without_latching():
    monitor = Monitor()
    monitor.step()
    assert monitor.fault == "" and not monitor.holding
    waiting = Monitor()
    waiting.system.GetInputPort("arm_status").FixValue(waiting.context, lcmt_panda_status())  # nothing yet
    waiting.simulator.AdvanceTo(0.02)
    assert waiting.holding and waiting.fault.startswith("waiting:") and "PANDA_STATUS" in waiting.fault
    waiting.step()  # the first status: it starts by itself
    assert waiting.fault == "" and not waiting.holding


@pytest.mark.parametrize("feed, expected", [
    (dict(arm_age=0.06), "arm_status on PANDA_STATUS is 0.06"),  # stopped or late
    (dict(arm_age=-0.06), "stamped 0.060 s ahead of this clock"),  # another clock (hardware.clock, time_scale)
    (dict(gripper_age=0.6), "gripper_status on PANDA_HAND_STATUS is 0.6"),
    (dict(control_mode=lcmt_panda_status.CONTROL_MODE_VELOCITY), "mode mismatch: PANDA_STATUS reports control mode 2"),
    (dict(robot_mode=lcmt_panda_status.kReflex), "robot mode 'reflex'"),
])
def test_each_fault_holds_at_once_and_names_itself(feed, expected):
    monitor = Monitor()
    monitor.step()
    monitor.step(**feed)
    assert monitor.holding and expected in monitor.fault, monitor.fault


def test_a_fault_is_put_down_to_the_peer_or_to_the_station_s_own_stall():
    late_peer = Monitor(camera=False)
    late_peer.step()
    late_peer.step(0.01, arm_age=0.06)  # checked 10 ms ago, the status 60 ms old: the peer is late
    stalled = Monitor(camera=False)
    stalled.step()
    stalled.step(0.2, arm_age=0.2)  # the station itself did not check for 200 ms
    assert late_peer.holding and stalled.holding
    assert [f["cause"] for f in late_peer.system.faults.latched] == ["peer"]
    assert [f["cause"] for f in stalled.system.faults.latched] == ["diagram"]
    assert stalled.system.faults.summary()["diagram"] == 1 and stalled.system.faults.latched[0]["check_gap_s"] > 0.19


def test_a_stopped_camera_holds_after_its_limit():
    monitor = Monitor()
    for _ in range(4):
        monitor.step(0.1, new_frame=False)
    assert not monitor.holding  # 0.4 s without a frame: within the 0.5 s limit
    monitor.step(0.11, new_frame=False)
    assert monitor.holding and "no frame on CAM for 0.51" in monitor.fault


def test_a_fault_clears_only_on_a_reset_edge_once_the_data_is_good():
    monitor = Monitor(camera=False)
    monitor.step()
    monitor.step(arm_age=0.2)
    fault = monitor.fault
    monitor.step()  # status fresh again: still latched
    assert monitor.holding and monitor.fault == fault
    monitor.reset(1.0)
    monitor.step(arm_age=0.2)  # a reset while stale does nothing
    assert monitor.holding
    monitor.step()  # reset still high, data good, but no new edge
    assert monitor.holding
    monitor.reset(0.0)
    monitor.step()
    monitor.reset(1.0)
    monitor.step()
    assert not monitor.holding and monitor.fault == ""


def test_a_slowed_wall_clock_counts_every_limit_in_rehearsal_seconds():
    # hardware.time_scale 0.25 (a rehearsal slowed down on a loaded machine): both sides stamp
    # and judge in rehearsal seconds, a quarter of the wall's, so the real 50 ms limit and 0.1 s
    # expiry stand for 0.2 s and 0.4 s of wall time
    wall = FakeClock()
    clock = WallClock(rate=0.25, source=lambda: wall.t)
    monitor = FaultMonitor([StatusStream("arm_status", "PANDA_STATUS", lcmt_panda_status(), 0.05, POSITION)], [],
                           0.005, clock)
    simulator = Simulator(monitor)
    context = simulator.get_mutable_context()
    monitor.GetInputPort("arm_status").FixValue(context, _status(clock.now(context)))
    simulator.Initialize()
    wall.t += 0.16  # 0.04 rehearsal seconds
    simulator.AdvanceTo(0.01)
    assert monitor.GetOutputPort(ports.FAULT).Eval(context) == ""
    wall.t += 0.08  # 0.06
    simulator.AdvanceTo(0.02)
    assert "is 0.060 s old (limit 0.050 s)" in monitor.GetOutputPort(ports.FAULT).Eval(context)

    panda = PandaDriverRules(0.002, 0.1, clock)
    simulator = Simulator(panda)
    context = simulator.get_mutable_context()
    home = np.asarray(arm_spec("panda").home_q)
    command = lcmt_panda_command()
    command.control_mode_expected, command.num_joint_position, command.joint_position = POSITION, 7, list(home + 0.1)
    command.utime = utime(clock, context) - int(0.09 * 1e6)  # 0.36 s of wall time ago: within the expiry
    panda.GetInputPort("command").FixValue(context, command)
    panda.GetInputPort("position").FixValue(context, home + 0.1)
    panda.GetInputPort(ports.ARM_STATE).FixValue(context, np.concatenate([home, np.zeros(7)]))
    simulator.AdvanceTo(0.01)
    assert np.allclose(panda.GetOutputPort("target").Eval(context), home + 0.1)  # accepted


def _gate(limits=HardwareLimits()):
    spec = arm_spec("panda")
    plant = make_control_plant(spec, np.asarray(spec.home_q))
    gate = CommandGate(plant, GRASP_FRAME, limits, 0.01)
    simulator = Simulator(gate)
    context = simulator.get_mutable_context()
    home = np.asarray(spec.home_q)
    gate.GetInputPort(ports.ARM_STATE).FixValue(context, np.concatenate([home, np.zeros(7)]))
    gate.GetInputPort("q_desired").FixValue(context, home)
    gate.GetInputPort("holding").FixValue(context, False)
    return gate, simulator, context, home


def test_joint_targets_stay_within_position_and_velocity_limits():
    gate, simulator, context, home = _gate()
    simulator.AdvanceTo(0.055)  # started and settled (sampled between the 10 ms updates)
    wild = home + np.array([5.0, -5.0, 5.0, -5.0, 5.0, 5.0, -5.0])
    gate.GetInputPort("q_desired").FixValue(context, wild)
    previous = np.asarray(gate.GetOutputPort("q_command").Eval(context)).copy()
    lim = gate.limits
    for k in range(1, 40):
        simulator.AdvanceTo(0.055 + 0.01 * k)
        q = np.asarray(gate.GetOutputPort("q_command").Eval(context)).copy()
        assert np.all(q >= lim.q_lo - 1e-12) and np.all(q <= lim.q_hi + 1e-12)
        assert np.all(np.abs(q - previous) <= lim.v_max * 0.01 + 1e-12)
        previous = q
    assert gate.GetOutputPort("use_robot_state").Eval(context)  # clamped: the IK restarts from the arm


def test_a_target_leaving_the_workspace_is_not_followed():
    gate, simulator, context, home = _gate(HardwareLimits(workspace_z=[0.29, 0.75]))  # G starts at z = 0.30
    simulator.AdvanceTo(0.05)
    lower = home.copy()
    lower[3] -= 0.3  # the elbow bends: G goes down
    assert gate.grasp_position(lower)[2] < 0.29
    gate.GetInputPort("q_desired").FixValue(context, lower)
    simulator.AdvanceTo(1.0)
    q = np.asarray(gate.GetOutputPort("q_command").Eval(context))
    assert 0.29 <= gate.grasp_position(q)[2] < 0.30  # went down to the box's floor, no further


def test_holding_freezes_the_targets():
    gate, simulator, context, home = _gate()
    simulator.AdvanceTo(0.05)
    gate.GetInputPort("q_desired").FixValue(context, home + 0.2)
    simulator.AdvanceTo(0.1)
    gate.GetInputPort("holding").FixValue(context, True)
    simulator.AdvanceTo(0.11)
    frozen = np.asarray(gate.GetOutputPort("q_command").Eval(context)).copy()
    simulator.AdvanceTo(0.5)
    assert np.array_equal(gate.GetOutputPort("q_command").Eval(context), frozen)
    assert np.allclose(gate.GetOutputPort("v_command").Eval(context), 0.0)


def test_hwsim_drivers_ignore_expired_commands():
    clock = FakeClock()
    home = np.asarray(arm_spec("gen3").home_q)
    state = np.concatenate([home, np.zeros(7)])
    jaco = JacoVelocityDriver(0.002, 0.1, clock)
    command = lcmt_jaco_command()
    command.num_joints, command.joint_velocity, command.joint_position = 7, [0.5] * 7, list(home)
    command.utime = int((clock.t - 0.2) * 1e6)  # 0.2 s old
    simulator = Simulator(jaco)
    context = simulator.get_mutable_context()
    jaco.GetInputPort("command").FixValue(context, command)
    jaco.GetInputPort(ports.ARM_STATE).FixValue(context, state)
    simulator.AdvanceTo(0.1)
    assert np.allclose(jaco.GetOutputPort("target").Eval(context), home)  # zero velocity
    command.utime = int(clock.t * 1e6)
    jaco.GetInputPort("command").FixValue(context, command)
    simulator.AdvanceTo(0.11)
    assert np.all(jaco.GetOutputPort("target").Eval(context) > home)

    panda = PandaDriverRules(0.002, 0.1, clock)
    simulator = Simulator(panda)
    context = simulator.get_mutable_context()
    home = np.asarray(arm_spec("panda").home_q)
    stale = lcmt_panda_command()
    stale.utime, stale.control_mode_expected, stale.num_joint_position = int((clock.t - 0.2) * 1e6), POSITION, 7
    stale.joint_position = list(home + 0.1)
    panda.GetInputPort("command").FixValue(context, stale)
    panda.GetInputPort("position").FixValue(context, home + 0.1)
    panda.GetInputPort(ports.ARM_STATE).FixValue(context, np.concatenate([home, np.zeros(7)]))
    simulator.AdvanceTo(0.1)
    assert np.allclose(panda.GetOutputPort("target").Eval(context), home)  # left at the last known command


# -- the station and hwsim in one process, on the simulation clock: the 50 ms limit in simulated
# seconds, however fast this machine runs it ----------------------------------------------------

def _moving_loop(arm: str) -> tuple[Loop, RigidTransform]:
    loop = Loop(without_cameras(Scenario(arm=arm)))
    loop.advance(0.2)
    X0 = RigidTransform(loop.out(ports.EE_POSE))
    target = RigidTransform(X0.rotation(), X0.translation() + [0.0, 0.2, -0.05])
    loop.fix(ports.EE_POSE_COMMAND, target)
    loop.advance(0.5)  # mid-motion
    assert loop.out(ports.FAULT) == ""
    return loop, target


def _sent_after(tap, t: float) -> list:
    return [m for (_, m), t_sim in zip(tap.messages, tap.sim_times) if t_sim > t]


@pytest.mark.parametrize("arm, channel, lcm_type", [("panda", "PANDA_COMMAND", lcmt_panda_command),
                                                    ("gen3", "KINOVA_GEN3_COMMAND", lcmt_jaco_command)])
def test_a_bridge_that_stops_mid_motion_ends_in_a_hold(arm, channel, lcm_type):
    loop, _ = _moving_loop(arm)
    commands = loop.tap(channel, lcm_type)
    loop.hwsim.inject(loop.root, status_stopped=True)
    stopped_at = loop.root.get_time()
    loop.advance(stopped_at + 0.4)
    fault, detected = loop.out(ports.FAULT), loop.fault_time()
    assert "arm_status on " + channel.replace("COMMAND", "STATUS") in fault and "limit 0.050 s" in fault
    assert detected is not None and detected - stopped_at < 0.1
    after = _sent_after(commands, detected + 0.02)  # the hold is in force within 20 ms of detection
    assert len(after) > 10
    if arm == "panda":
        assert all(m.joint_position == after[0].joint_position for m in after)  # frozen targets
    else:
        assert all(np.allclose(m.joint_velocity, 0.0) for m in after)  # zero velocities
    v = loop.sim_out(ports.ARM_STATE)[7:]
    assert np.linalg.norm(v) < 0.01  # the simulated arm stands still


def test_late_status_holds_and_resumes_only_after_a_reset():
    loop, target = _moving_loop("panda")
    loop.hwsim.inject(loop.root, status_delay=0.08)  # status arrives, but 80 ms late
    t = loop.root.get_time()
    loop.advance(t + 0.2)
    assert "is 0.08" in loop.out(ports.FAULT)
    loop.hwsim.inject(loop.root, status_delay=0.0)  # the stream is good again
    loop.advance(t + 0.4)
    held = loop.sim_out(ports.EE_POSE).translation().copy()
    loop.advance(t + 0.7)
    assert loop.out(ports.FAULT) != ""  # still latched
    assert np.linalg.norm(loop.sim_out(ports.EE_POSE).translation() - held) < 1e-3  # and still held
    loop.fix(ports.FAULT_RESET, [1.0])
    loop.advance(t + 2.3)
    assert loop.out(ports.FAULT) == ""
    assert np.linalg.norm(loop.sim_out(ports.EE_POSE).translation() - target.translation()) < 0.003


def test_a_mode_mismatch_holds():
    loop, _ = _moving_loop("panda")
    loop.hwsim.inject(loop.root, control_mode=lcmt_panda_status.CONTROL_MODE_TORQUE)
    t = loop.root.get_time()
    loop.advance(t + 0.15)
    assert "mode mismatch" in loop.out(ports.FAULT) and loop.fault_time() - t < 0.1


def test_a_pose_command_below_the_table_stops_at_the_workspace_floor():
    hardware = HardwareConfig(limits=HardwareLimits(workspace_z=[0.12, 0.75]))
    loop = Loop(without_cameras(Scenario(arm="gen3", hardware=hardware)))
    loop.advance(0.2)
    X0 = RigidTransform(loop.out(ports.EE_POSE))
    loop.fix(ports.EE_POSE_COMMAND, RigidTransform(X0.rotation(), X0.translation() + [0.0, 0.0, -0.5]))
    loop.advance(2.5)
    z = loop.sim_out(ports.EE_POSE).translation()[2]
    assert 0.117 < z < 0.125  # held at the floor of the box, the table 12 cm below
    assert loop.out(ports.FAULT) == ""  # a clamp, not a fault
