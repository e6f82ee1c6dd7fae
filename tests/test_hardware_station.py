"""The hardware station: the simulated station's ports and types, wall-clock stamps, its clock, kinematics."""

import time

import numpy as np
import pytest
from drake import lcmt_jaco_command, lcmt_panda_command, lcmt_panda_status
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.errors import ScenarioError
from graspdiagram.scenario import HardwareConfig, Pose, Scenario, load_scenario, without_cameras
from graspdiagram.station import ports
from graspdiagram.station.factory import make_station
from graspdiagram.station.hardware.bus import ARM_CHANNELS
from graspdiagram.station.hardware.clock import SIMULATION_EPOCH, WallClock, clock_for, utime
from graspdiagram.station.sim_station import camera_in_grasp_frame
from tests.conftest import REPO
from tests.hardware_loop import Loop

ARMS = ["panda", "gen3"]


def _port_signature(system):
    """(name, data type, size or value type) of every port, in order."""
    def kind(port, value):
        return (port.get_name(), str(port.get_data_type()), port.size() if port.size() else type(value.get_value()))
    inputs = [kind(p, p.Allocate()) for p in (system.get_input_port(i) for i in range(system.num_input_ports()))]
    outputs = [kind(p, p.Allocate()) for p in (system.get_output_port(i) for i in range(system.num_output_ports()))]
    return inputs, outputs


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("scenario_of", [
    lambda arm: Scenario(arm=arm),
    lambda arm: without_cameras(Scenario(arm=arm)),
    lambda arm: load_scenario(REPO / "diagrams" / "gen3_tabletop.yaml"),  # a second camera
], ids=["wrist", "no-camera", "overhead"])
def test_ports_and_types_match_the_simulated_station(arm, scenario_of):
    scenario = scenario_of(arm)
    scenario.arm = arm
    sim, hw = make_station(scenario), make_station(scenario, hardware=True)
    assert _port_signature(hw) == _port_signature(sim)
    inputs, outputs = _port_signature(hw)
    assert [p[0] for p in inputs][: len(ports.INPUTS)] == list(ports.INPUTS)
    assert set(ports.OUTPUTS) <= {p[0] for p in outputs}
    image_types = {name: t for name, _, t in outputs if name.endswith("_image")}
    assert image_types["color_image"] is ImageRgba8U and image_types["depth_image"] is ImageDepth32F


def test_the_simulated_station_reports_no_fault():
    sim = make_station(without_cameras(Scenario()))
    context = sim.CreateDefaultContext()
    sim.GetInputPort(ports.FAULT_RESET).FixValue(context, [1.0])
    assert sim.GetOutputPort(ports.FAULT).Eval(context) == ""


@pytest.mark.parametrize("arm, lcm_type", [("panda", lcmt_panda_command), ("gen3", lcmt_jaco_command)])
def test_command_stamps_are_the_wall_clock_when_they_go_out(arm, lcm_type):
    """The simulation starts at t = 0; a real driver compares stamps with its wall clock, so
    each command is stamped with the wall clock when it is published: after the run began and
    before it arrives, never a cached stamp (whatever this machine's speed)."""
    loop = Loop(without_cameras(Scenario(arm=arm)), clock=WallClock())
    commands = loop.tap(ARM_CHANNELS[arm][0], lcm_type)
    began = time.time()
    loop.advance(0.5)
    assert len(commands.messages) >= 30  # 100 Hz once the status arrived
    stamps = np.array([m.utime * 1e-6 for _, m in commands.messages])
    arrivals = np.array([arrived for arrived, _ in commands.messages])
    assert np.all(stamps >= began - 1e-6) and np.all(stamps <= arrivals + 1e-6)
    assert np.all(np.diff(stamps) > 0)  # a fresh stamp on every message
    assert abs(time.time() - loop.root.get_time()) > 1e6  # the context time is not the wall clock
    last = commands.messages[-1][1]
    if arm == "panda":
        assert last.control_mode_expected == lcmt_panda_status.CONTROL_MODE_POSITION
        assert last.num_joint_position == 7 and last.num_joint_velocity == 0 and last.num_joint_torque == 0
    else:
        assert last.num_joints == 7 and np.allclose(last.joint_velocity, 0.0, atol=1e-3)  # nothing commanded


def test_nothing_is_commanded_before_the_first_status():
    station = make_station(without_cameras(Scenario()), hardware=True)
    sent = []
    station.lcm.Subscribe("PANDA_COMMAND", sent.append)
    simulator = Simulator(station)
    simulator.AdvanceTo(0.2)
    station.lcm.HandleSubscriptions(0)
    assert sent == []
    fault = station.GetOutputPort(ports.FAULT).Eval(station.GetMyContextFromRoot(simulator.get_context()))
    assert fault.startswith("waiting:") and "PANDA_STATUS" in fault


def test_camera_pose_uses_the_calibrated_mount():
    mount = Pose([0.01, -0.05, 0.02], [0.0, 0.0, 90.0])
    scenario = without_cameras(Scenario(hardware=HardwareConfig(camera_mount=mount)))
    station = make_station(scenario, hardware=True)
    context = station.CreateDefaultContext()
    X_WG = station.GetOutputPort(ports.EE_POSE).Eval(context)
    X_WC = station.GetOutputPort(ports.CAMERA_POSE).Eval(context)
    X_GC = X_WG.inverse().multiply(X_WC)
    assert np.allclose(X_GC.GetAsMatrix4(), mount.to_rigid_transform().GetAsMatrix4(), atol=1e-9)


def test_default_camera_mount_is_the_models():
    station = make_station(Scenario(arm="gen3"), hardware=True)
    context = station.CreateDefaultContext()
    X_GC = station.GetOutputPort(ports.EE_POSE).Eval(context).inverse().multiply(
        station.GetOutputPort(ports.CAMERA_POSE).Eval(context))
    expected = camera_in_grasp_frame(Scenario(arm="gen3"))
    assert np.allclose(X_GC.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-9)


def test_channels_come_from_the_scenario():
    scenario = load_scenario(text="arm: gen3\ncameras: {}\nhardware: {channels: {arm_status: MY_GEN3_STATUS}}")
    station = make_station(scenario, hardware=True)
    assert station.channels.arm_status == "MY_GEN3_STATUS"
    assert station.channels.arm_command == "KINOVA_GEN3_COMMAND"
    assert station.channels.gripper_command == "ROBOTIQ_2F85_COMMAND"


def test_the_scenario_names_the_clock_and_a_wrong_one_is_refused():
    assert clock_for(HardwareConfig()) == WallClock()  # a real arm: the wall clock, real time
    assert clock_for(HardwareConfig(time_scale=0.25)) == WallClock(rate=0.25)
    simulated = clock_for(HardwareConfig(clock="simulation"))
    context = LeafSystem().CreateDefaultContext()
    context.SetTime(2.5)
    assert simulated.now(context) == SIMULATION_EPOCH + 2.5 and utime(simulated, context) > 0
    with pytest.raises(ScenarioError, match="hardware.clock"):
        clock_for(HardwareConfig(clock="gps"))
    with pytest.raises(ScenarioError, match="hardware.time_scale"):
        clock_for(HardwareConfig(time_scale=1.5))
    with pytest.raises(ScenarioError, match="hardware.time_scale"):
        clock_for(HardwareConfig(clock="simulation", time_scale=0.5))


def test_a_bad_hardware_field_is_refused_naming_it():
    with pytest.raises(ScenarioError, match="hardware.status_age_limit"):
        load_scenario(text="hardware: {status_age_limit: -1}")
    with pytest.raises(ScenarioError, match="hardware.limits.workspace_z"):
        load_scenario(text="hardware: {limits: {workspace_z: [0.5, 0.1]}}")
