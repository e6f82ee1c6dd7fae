"""The simulated station: both arms, same ports, Cartesian commands, grasps, camera."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.control.scripted_pick import run_scripted_pick
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario
from graspdiagram.station import make_station, ports
from graspdiagram.station.ports import EeCommandMode

ARMS = ["panda", "gen3"]


def _station(arm, objects=(), camera=False):
    scenario = Scenario(arm=arm, objects=list(objects))
    scenario.camera.enabled = camera
    return make_station(scenario)


def _simulator(station):
    builder = DiagramBuilder()
    builder.AddSystem(station)
    simulator = Simulator(builder.Build())
    return simulator, station.GetMyMutableContextFromRoot(simulator.get_mutable_context())


def _port_names(system):
    return (
        [system.get_input_port(i).get_name() for i in range(system.num_input_ports())],
        [system.get_output_port(i).get_name() for i in range(system.num_output_ports())],
    )


def test_both_arms_have_the_same_ports():
    names = {arm: _port_names(_station(arm, camera=True)) for arm in ARMS}
    assert names["panda"] == names["gen3"]
    inputs, outputs = names["panda"]
    assert set(ports.INPUTS) <= set(inputs)
    assert set(ports.OUTPUTS) <= set(outputs)


def test_disabled_camera_keeps_the_ports():
    assert _port_names(_station("panda", camera=False)) == _port_names(_station("panda", camera=True))


@pytest.mark.parametrize("arm", ARMS)
def test_pose_command_15cm_away_is_reached(arm):
    station = _station(arm)
    simulator, context = _simulator(station)
    X0 = station.GetOutputPort(ports.EE_POSE).Eval(context)
    offset = np.array([0.09, -0.09, -0.075])
    assert np.linalg.norm(offset) == pytest.approx(0.15, abs=0.005)
    target = RigidTransform(X0.rotation().multiply(RotationMatrix.MakeZRotation(0.3)), X0.translation() + offset)
    station.GetInputPort(ports.EE_POSE_COMMAND).FixValue(context, target)
    simulator.AdvanceTo(3.0)
    X = station.GetOutputPort(ports.EE_POSE).Eval(context)
    assert np.linalg.norm(X.translation() - target.translation()) < 0.002
    angle = X.rotation().multiply(target.rotation().inverse()).ToAngleAxis().angle()
    assert np.degrees(angle) < 2.0


@pytest.mark.parametrize("arm", ARMS)
def test_twist_command_moves_the_hand_that_way(arm):
    station = _station(arm)
    simulator, context = _simulator(station)
    p0 = station.GetOutputPort(ports.EE_POSE).Eval(context).translation().copy()
    station.GetInputPort(ports.EE_TWIST_COMMAND).FixValue(context, [0, 0, 0, 0.0, 0.05, -0.03])
    station.GetInputPort(ports.EE_COMMAND_MODE).FixValue(context, EeCommandMode.TWIST)
    simulator.AdvanceTo(1.0)
    moved = station.GetOutputPort(ports.EE_POSE).Eval(context).translation() - p0
    direction = np.array([0.0, 0.05, -0.03]) / np.linalg.norm([0.05, 0.03])
    assert moved @ direction > 0.04  # ~0.058 m commanded over 1 s, minus the start-up lag
    assert np.linalg.norm(moved - (moved @ direction) * direction) < 0.005


def test_no_command_holds_still():
    station = _station("panda")
    simulator, context = _simulator(station)
    p0 = station.GetOutputPort(ports.EE_POSE).Eval(context).translation().copy()
    simulator.AdvanceTo(1.0)
    assert np.linalg.norm(station.GetOutputPort(ports.EE_POSE).Eval(context).translation() - p0) < 1e-3


@pytest.mark.parametrize("arm", ARMS)
def test_grasps_a_box_lifts_it_10cm_and_holds(arm):
    scenario = Scenario(arm=arm, objects=[ObjectPlacement("small_box")], placement=RandomPlacement(seed=4))
    scenario.camera.enabled = False
    result = run_scripted_pick(scenario, "small_box")
    assert result.outcome.success, result.outcome.reason
    assert result.outcome.lift_height == pytest.approx(0.10, abs=0.02)
    assert result.outcome.held_seconds >= 1.0
    assert result.outcome.position_error < 0.01


@pytest.mark.parametrize("arm", ARMS)
def test_empty_close_reports_a_closed_gripper(arm):
    station = _station(arm)
    simulator, context = _simulator(station)
    station.GetInputPort(ports.GRIPPER_COMMAND).FixValue(context, [0.0, 40.0])
    simulator.AdvanceTo(2.0)
    width, rate, force = station.GetOutputPort(ports.GRIPPER_STATE).Eval(context)
    assert width < 0.004 and abs(rate) < 0.01


def test_open_command_opens_to_the_commanded_width():
    station = _station("gen3")
    simulator, context = _simulator(station)
    station.GetInputPort(ports.GRIPPER_COMMAND).FixValue(context, [0.05, 40.0])
    simulator.AdvanceTo(2.0)
    assert station.GetOutputPort(ports.GRIPPER_STATE).Eval(context)[0] == pytest.approx(0.05, abs=0.002)


@pytest.mark.parametrize("arm", ARMS)
def test_camera_sees_the_table_at_the_right_depth(arm):
    station = _station(arm, camera=True)
    simulator, context = _simulator(station)
    simulator.AdvanceTo(0.15)
    color = station.GetOutputPort(ports.COLOR_IMAGE).Eval(context).data
    depth = station.GetOutputPort(ports.DEPTH_IMAGE).Eval(context).data[:, :, 0]
    X_WC = station.GetOutputPort(ports.CAMERA_POSE).Eval(context)
    assert color.shape[:2] == (480, 640) and color[:, :, :3].std() > 1.0
    assert np.isfinite(depth).mean() > 0.5
    # The camera looks straight down: depth at the image centre = its height above the table.
    assert X_WC.rotation().col(2) @ [0, 0, -1] > 0.999
    assert depth[240, 320] == pytest.approx(X_WC.translation()[2], abs=0.01)


def test_camera_pose_is_off_the_tool_axis_and_looks_along_it():
    station = _station("panda", camera=True)
    context = station.CreateDefaultContext()
    X_WG = station.GetOutputPort(ports.EE_POSE).Eval(context)
    X_WC = station.GetOutputPort(ports.CAMERA_POSE).Eval(context)
    assert X_WC.rotation().col(2) @ X_WG.rotation().col(2) > 0.999
    assert 0.03 < np.linalg.norm((X_WC.translation() - X_WG.translation())[:2]) < 0.1


def test_objects_start_where_the_scenario_puts_them():
    station = _station("panda", objects=[ObjectPlacement("mug", pose=Pose([0.5, 0.1, 0.0], [0, 0, 90]))])
    X = station.object_pose(station.CreateDefaultContext(), "mug")
    assert np.allclose(X.translation(), [0.5, 0.1, 0.0])
