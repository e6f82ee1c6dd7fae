"""Single-demo systems: the network and servo with fixed images, and one simulated grasp."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import ImageRgba8U

from graspdiagram.control.servo import (DemoMotion, Phase, ServoConfig, SingleDemoServo, grasp_angle_difference,
                                        is_settled, search_spiral)
from graspdiagram.perception.grasp_net_system import GraspNetSystem, analyse
from graspdiagram.single_demo.trainer import TrainedNet
from graspdiagram.station import ports
from graspdiagram.station.ports import EeCommandMode
from tests.grasp_fixtures import synthetic_frame

# Camera looking straight down: image +u is world +x, image +v is world -y.
X_WC = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.5, 0.0, 0.35])
X_WG = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.44, 0.0, 0.25])
MOTION = DemoMotion(X_HoverGrasp=RigidTransform([0.06, 0.0, 0.2]).GetAsMatrix4(), grasp_width=0.0, grasp_force=40.0, open_width=0.08)


def _image(rgb):
    image = ImageRgba8U(rgb.shape[1], rgb.shape[0])
    image.mutable_data[:, :, :3] = rgb
    image.mutable_data[:, :, 3] = 255
    return image


def _servo_loop(net, rgb, seconds, config=ServoConfig(), demo_frame=None):
    """Net + servo with a fixed image and fixed poses; returns outputs after `seconds`.
    With a demonstration frame the servo aims where the net sees the object in it."""
    builder = DiagramBuilder()
    grasp_net = builder.AddSystem(GraspNetSystem(period=0.1))
    motion = MOTION
    if demo_frame is not None:
        reference = analyse(net, demo_frame)
        motion = dataclasses.replace(MOTION, target_uv=tuple(reference.peak_uv), target_angle=reference.angle)
    servo = builder.AddSystem(SingleDemoServo((640, 480), config))
    builder.Connect(grasp_net.GetOutputPort("activation"), servo.GetInputPort("activation"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    grasp_context = grasp_net.GetMyMutableContextFromRoot(root)
    grasp_net.GetInputPort(ports.COLOR_IMAGE).FixValue(grasp_context, _image(rgb))
    grasp_net.GetInputPort("model").FixValue(grasp_context, TrainedNet(net, {}))
    servo_context = servo.GetMyMutableContextFromRoot(root)
    servo.GetInputPort(ports.EE_POSE).FixValue(servo_context, X_WG)
    servo.GetInputPort(ports.CAMERA_POSE).FixValue(servo_context, X_WC)
    servo.GetInputPort("attempt").FixValue(servo_context, 0)
    servo.GetInputPort("motion").FixValue(servo_context, motion)
    simulator.AdvanceTo(seconds)
    out = {name: servo.GetOutputPort(name).Eval(servo_context) for name in
           ("status", ports.EE_TWIST_COMMAND, ports.EE_COMMAND_MODE, ports.EE_POSE_COMMAND)}
    out["activation"] = grasp_net.GetOutputPort("activation").Eval(grasp_net.GetMyContextFromRoot(root))
    return out


def test_servo_moves_toward_the_object_and_turns_the_right_way(trained_bar):
    _, net, _, _ = trained_bar
    # The bar 70 px right of centre and turned 25 deg counter-clockwise as displayed.
    rgb = synthetic_frame("bar", center=(390, 240), angle_deg=25.0)
    out = _servo_loop(net, rgb, 0.35)
    assert out["status"].phase == Phase.SERVO
    assert out[ports.EE_COMMAND_MODE] == EeCommandMode.TWIST
    activation = out["activation"]
    assert activation.peak_uv[0] == pytest.approx(390, abs=12)
    assert np.degrees(activation.angle) == pytest.approx(25, abs=8)
    w, v = np.asarray(out[ports.EE_TWIST_COMMAND][:3]), np.asarray(out[ports.EE_TWIST_COMMAND][3:])
    # Image +u is world +x: the camera must move that way...
    v_camera = v - np.cross(w, X_WG.translation() - X_WC.translation())
    assert v_camera[0] > 0.01 and abs(v_camera[1]) < 0.3 * v_camera[0] and v_camera[2] == 0
    # ... and turn by -theta about its own +Z (the object appears turned by +theta).
    w_C = X_WC.rotation().inverse() @ w
    assert w_C[2] < -0.1


def test_servo_converges_on_a_centred_upright_object_and_replays_the_demo(trained_bar):
    frame, net, _, _ = trained_bar
    out = _servo_loop(net, frame, 1.0, demo_frame=frame)
    status = out["status"]
    assert status.phase in (Phase.REPLAY, Phase.CLOSE), status.history
    expected = X_WG.multiply(RigidTransform(MOTION.X_HoverGrasp))
    assert np.allclose(out[ports.EE_POSE_COMMAND].translation(), expected.translation())
    assert out[ports.EE_COMMAND_MODE] == EeCommandMode.POSE


def test_servo_gives_up_with_a_reason_when_the_object_is_lost(trained_bar):
    _, net, _, _ = trained_bar
    empty = synthetic_frame("none", color=(150, 130, 110))  # nothing but the table
    out = _servo_loop(net, empty, 2.5, ServoConfig(lost_after=1.0, search_rings=0))
    assert out["status"].phase == Phase.FAILED
    assert "lost object" in out["status"].reason
    assert np.allclose(out[ports.EE_TWIST_COMMAND], 0.0)
    assert out[ports.EE_COMMAND_MODE] == EeCommandMode.HOLD


def test_servo_searches_in_the_hover_plane_before_giving_up(trained_bar):
    _, net, _, _ = trained_bar
    empty = synthetic_frame("none", color=(150, 130, 110))
    config = ServoConfig(lost_after=0.3, search_step=0.02, search_rings=1, search_speed=0.1, max_searches=1)
    out = _servo_loop(net, empty, 1.0, config)
    assert out["status"].phase == Phase.SEARCH and out[ports.EE_COMMAND_MODE] == EeCommandMode.TWIST
    w, v = np.asarray(out[ports.EE_TWIST_COMMAND][:3]), np.asarray(out[ports.EE_TWIST_COMMAND][3:])
    assert np.allclose(w, 0.0) and v[2] == 0.0 and np.linalg.norm(v) > 0.05  # a sweep, no turn
    # The spiral (0.2 m at 0.1 m/s) ends without a sighting: a reason, and the arm holds.
    out = _servo_loop(net, empty, 3.0, config)
    assert out["status"].phase == Phase.FAILED
    assert "after 1 search(es) within 2 cm" in out["status"].reason
    assert out[ports.EE_COMMAND_MODE] == EeCommandMode.HOLD


def test_search_spiral_rings_surround_the_start():
    path = search_spiral(np.array([0.5, 0.0]), ServoConfig(search_step=0.05, search_rings=2))
    assert np.allclose(path[0], [0.5, 0.0])
    offsets = np.abs(path[1:] - [0.5, 0.0]).max(axis=1)
    assert np.allclose(offsets[:9], 0.05) and np.allclose(offsets[9:], 0.10)
    assert {tuple(np.sign(np.round(p - [0.5, 0.0], 6))) for p in path[1:]} >= {(1, 1), (-1, 1), (-1, -1), (1, -1)}


def test_grasp_angle_difference_is_taken_modulo_a_half_turn():
    assert np.degrees(grasp_angle_difference(np.radians(-137), 0.0)) == pytest.approx(43.0)
    assert np.degrees(grasp_angle_difference(np.radians(80), np.radians(-80))) == pytest.approx(-20.0)
    assert np.degrees(grasp_angle_difference(np.radians(10), np.radians(4))) == pytest.approx(6.0)


def test_settling_uses_the_mean_of_a_peak_that_hops_between_cells():
    config = ServoConfig()
    hopping = ((0.0, 16.0, 0.0), (0.0, -16.0, 0.0), (0.0, 15.0, 0.0))  # one cell either side
    assert is_settled(hopping, config)
    passing = ((0.0, 40.0, 0.0), (0.0, 0.0, 0.0), (0.0, -40.0, 0.0))  # moving through the centre
    assert not is_settled(passing, config)
    assert not is_settled(((30.0, 0.0, 0.0),) * 3, config)
    assert not is_settled(((0.0, 0.0, np.radians(10)),) * 3, config)
    assert not is_settled(((0.0, 0.0, 0.0),) * 2, config)


def test_servo_times_out_instead_of_wandering(trained_bar):
    _, net, _, _ = trained_bar
    rgb = synthetic_frame("bar", center=(390, 240))  # never centred: the image is fixed
    out = _servo_loop(net, rgb, 1.2, ServoConfig(servo_timeout=1.0))
    assert out["status"].phase == Phase.FAILED and "timeout" in out["status"].reason
    assert np.allclose(out[ports.EE_TWIST_COMMAND], 0.0)
