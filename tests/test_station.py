"""The simulated station: both arms, same ports, Cartesian commands, grasps, camera."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import ContactModel
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.control.scripted_pick import run_scripted_pick
from graspdiagram.errors import ScenarioError
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario, load_scenario, without_cameras
from graspdiagram.station import ports
from graspdiagram.station.factory import make_station
from graspdiagram.station.ports import EeCommandMode
from graspdiagram.station.sim_station import camera_in_grasp_frame

ARMS = ["panda", "gen3"]


def _station(arm, objects=(), camera=False):
    scenario = Scenario(arm=arm, objects=list(objects))
    return make_station(scenario if camera else without_cameras(scenario))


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
    X0 = RigidTransform(station.GetOutputPort(ports.EE_POSE).Eval(context))  # a copy: Eval gives the cache
    offset = np.array([0.09, -0.09, -0.075])  # 0.15 m
    target = RigidTransform(X0.rotation().multiply(RotationMatrix.MakeZRotation(0.3)), X0.translation() + offset)
    station.GetInputPort(ports.EE_POSE_COMMAND).FixValue(context, target)
    simulator.AdvanceTo(3.0)
    X = station.GetOutputPort(ports.EE_POSE).Eval(context)
    assert np.linalg.norm(X.translation() - X0.translation()) == pytest.approx(0.15, abs=0.003)  # it moved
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
    scenario = without_cameras(Scenario(arm=arm, objects=[ObjectPlacement("small_box")], placement=RandomPlacement(seed=4)))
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


def test_unknown_arm_is_refused_naming_the_field():
    with pytest.raises(ScenarioError) as err:
        make_station(Scenario(arm="ur5"))
    assert "unknown arm 'ur5'" in err.value.problem and "'arm'" in err.value.problem
    assert "gen3, panda" in err.value.fix


def test_plant_config_reaches_the_plant():
    scenario = without_cameras(load_scenario(text="plant_config: {time_step: 0.004, contact_model: point}"))
    station = make_station(scenario)
    assert station.plant.time_step() == 0.004
    assert station.plant.get_contact_model() == ContactModel.kPoint
    assert make_station(without_cameras(Scenario())).plant.time_step() == Scenario().plant_config.time_step


def test_wrist_camera_size_and_rate_come_from_the_scenario():
    scenario = load_scenario(text="cameras: {wrist: {width: 160, height: 120, fps: 4}}")
    station = make_station(scenario)
    assert (station.camera_intrinsics.width, station.camera_intrinsics.height) == (160, 120)
    simulator, context = _simulator(station)
    # Lower the camera at 5 cm/s: the depth under it changes at every frame (0.25 s apart) and
    # not in between.
    station.GetInputPort(ports.EE_TWIST_COMMAND).FixValue(context, [0, 0, 0, 0.0, 0.0, -0.05])
    station.GetInputPort(ports.EE_COMMAND_MODE).FixValue(context, EeCommandMode.TWIST)

    def depth_at(t):
        simulator.AdvanceTo(t)
        image = station.GetOutputPort(ports.DEPTH_IMAGE).Eval(context)
        assert (image.width(), image.height()) == (160, 120)
        return float(image.data[60, 80, 0])

    first, same_frame, next_frame = depth_at(0.55), depth_at(0.70), depth_at(0.80)
    assert first == same_frame  # held between frames at 0.5 and 0.75
    assert first - next_frame > 0.005  # ~1.25 cm lower at the next frame


def test_wrist_camera_x_pb_is_relative_to_the_mount_frame():
    base = make_station(Scenario(arm="gen3"))
    moved = make_station(load_scenario(text="arm: gen3\ncameras: {wrist: {X_PB: {translation: [0, 0, 0.02]}}}"))
    X_base = base.GetOutputPort(ports.CAMERA_POSE).Eval(base.CreateDefaultContext())
    X_moved = moved.GetOutputPort(ports.CAMERA_POSE).Eval(moved.CreateDefaultContext())
    # 2 cm along the camera's own optical axis.
    assert np.allclose(X_moved.translation() - X_base.translation(), 0.02 * X_base.rotation().col(2), atol=1e-9)
    X_GC = camera_in_grasp_frame(load_scenario(text="arm: gen3\ncameras: {wrist: {X_PB: {translation: [0, 0, 0.02]}}}"))
    X_WG = moved.GetOutputPort(ports.EE_POSE).Eval(moved.CreateDefaultContext())
    assert np.allclose(X_WG.multiply(X_GC).GetAsMatrix4(), X_moved.GetAsMatrix4(), atol=1e-9)


def test_a_fixed_camera_gets_its_own_ports_and_sees_the_table_from_its_pose():
    scenario = load_scenario(text="""
cameras:
  top:
    width: 64
    height: 48
    depth: true
    X_PB: {translation: [0.4, 0.4, 0.8], rotation: !Rpy {deg: [180, 0, 0]}}  # beside the arm
""")
    station = make_station(scenario)
    simulator, context = _simulator(station)
    simulator.AdvanceTo(0.01)  # the first frame is taken at t = 0
    depth = station.GetOutputPort("top_depth_image").Eval(context).data[:, :, 0]
    assert depth.shape == (48, 64)
    assert depth[24, 32] == pytest.approx(0.8, abs=0.005)  # straight down onto the table top z = 0
    assert station.GetOutputPort("top_color_image").Eval(context).data.shape[:2] == (48, 64)
