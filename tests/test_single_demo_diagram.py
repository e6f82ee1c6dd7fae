"""The single-demo method as one diagram: the supervisor and the monitor with fixed inputs, and
one simulated run (demonstrate, train in the background, the net swapped in, two attempts)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageRgba8U

from graspdiagram.control.servo import Phase as ServoPhase
from graspdiagram.control.servo import ServoStatus
from graspdiagram.control.waypoints import Waypoint
from graspdiagram.errors import GraspDiagramError
from graspdiagram.harness.rehearsal import build_rehearsal
from graspdiagram.harness.single_demo_runner import SingleDemoRunner
from graspdiagram.inbox import Inbox
from graspdiagram.learning.grasp_train import TrainConfig
from graspdiagram.offload import WorkResult, WorkStatus
from graspdiagram.perception.grasp_net_system import GraspActivation
from graspdiagram.scenario import ObjectPlacement, Pose, Scenario
from graspdiagram.single_demo.diagram import build_single_demo_diagram
from graspdiagram.single_demo.monitor import AttemptMonitor
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.single_demo.supervisor import Attempt, Demonstrate, Learn, Phase, SingleDemoSupervisor
from graspdiagram.single_demo.trainer import TrainedNet, Trainer
from graspdiagram.station import ports
from graspdiagram.station.ports import EeCommandMode
from graspdiagram.values import Demonstration


def _supervisor_context(inbox):
    """The supervisor alone in a Simulator, its inputs fixed: (system, simulator, context)."""
    supervisor = SingleDemoSupervisor(inbox, "panda", RigidTransform(), open_width=0.08, grasp_force=40.0)
    simulator = Simulator(supervisor)
    context = simulator.get_mutable_context()
    supervisor.GetInputPort(ports.EE_POSE).FixValue(context, RigidTransform([0.5, 0.0, 0.4]))
    supervisor.GetInputPort(ports.COLOR_IMAGE).FixValue(context, ImageRgba8U(64, 48))
    supervisor.GetInputPort("servo_status").FixValue(context, ServoStatus())
    supervisor.GetInputPort("results").FixValue(context, ())
    supervisor.GetInputPort("train_result").FixValue(context, WorkResult())
    supervisor.GetInputPort("servo_" + ports.EE_POSE_COMMAND).FixValue(context, RigidTransform())
    supervisor.GetInputPort("servo_" + ports.EE_TWIST_COMMAND).FixValue(context, np.zeros(6))
    supervisor.GetInputPort("servo_" + ports.EE_COMMAND_MODE).FixValue(context, EeCommandMode.TWIST)
    supervisor.GetInputPort("servo_" + ports.GRIPPER_COMMAND).FixValue(context, [0.0, 40.0])
    return supervisor, simulator, context


def test_an_attempt_before_any_demonstration_is_refused_and_the_arm_holds():
    inbox = Inbox()
    supervisor, simulator, context = _supervisor_context(inbox)
    inbox.say(Attempt())
    simulator.AdvanceTo(0.05)
    status = supervisor.GetOutputPort("status").Eval(context)
    assert status.phase == Phase.WAIT_DEMO and status.requests == 1 and status.refusals == 1
    assert "demonstrate first" in status.message
    assert supervisor.GetOutputPort(ports.EE_COMMAND_MODE).Eval(context) == EeCommandMode.HOLD
    assert supervisor.GetOutputPort("attempt").Eval(context) == -1  # the servo never started


def test_a_demonstration_is_played_as_pose_commands_and_a_script_without_a_frame_is_refused():
    inbox = Inbox()
    supervisor, simulator, context = _supervisor_context(inbox)
    X_WHover = RigidTransform([0.5, 0.0, 0.3])
    inbox.say(Demonstrate("box", (Waypoint(1.0, X_WHover, 0.08, 40.0, "hover"),)))
    simulator.AdvanceTo(0.05)
    status = supervisor.GetOutputPort("status").Eval(context)
    assert status.refusals == 1 and "no 'frame' segment" in status.message
    script = (Waypoint(1.0, X_WHover, 0.08, 40.0, "frame"), Waypoint(1.0, RigidTransform([0.5, 0.0, 0.1]), 0.0, 40.0, "close"))
    inbox.say(Demonstrate("box", script))
    simulator.AdvanceTo(0.10)
    status = supervisor.GetOutputPort("status").Eval(context)
    assert status.phase == Phase.DEMONSTRATE
    simulator.AdvanceTo(status.phase_start + 0.5)
    assert supervisor.GetOutputPort(ports.EE_COMMAND_MODE).Eval(context) == EeCommandMode.POSE
    assert np.allclose(supervisor.GetOutputPort(ports.EE_POSE_COMMAND).Eval(context).translation(), [0.5, 0.0, 0.3])
    simulator.AdvanceTo(status.phase_start + 1.5)  # into "close": the second waypoint, the gripper shut
    assert np.allclose(supervisor.GetOutputPort(ports.EE_POSE_COMMAND).Eval(context).translation(), [0.5, 0.0, 0.1])
    assert supervisor.GetOutputPort(ports.GRIPPER_COMMAND).Eval(context)[0] == 0.0
    assert supervisor.GetOutputPort("status").Eval(context).hover is not None  # the frame was taken
    inbox.say(Attempt())  # while demonstrating: refused, not queued silently
    simulator.AdvanceTo(status.phase_start + 1.6)
    status = supervisor.GetOutputPort("status").Eval(context)
    assert status.refusals == 2 and "busy (demonstrate)" in status.message


def test_a_demonstration_recorded_elsewhere_is_learned_and_the_trained_net_goes_out():
    inbox = Inbox()
    supervisor, simulator, context = _supervisor_context(inbox)
    demo = Demonstration(object_name="box", arm="panda", X_WHover=RigidTransform([0.5, 0.0, 0.3]).GetAsMatrix4(),
                         X_WGrasp=np.eye(4), gripper_width=0.0, gripper_force=40.0,
                         hover_rgb=np.zeros((48, 64, 3), np.uint8))
    inbox.say(Learn(demo))
    simulator.AdvanceTo(0.05)
    status = supervisor.GetOutputPort("status").Eval(context)
    assert status.phase == Phase.TRAIN and status.refusals == 0
    asked = supervisor.GetOutputPort("train_request").Eval(context)
    assert asked.inputs is demo and supervisor.GetOutputPort("model").Eval(context) is None
    # The start pose keeps the hover's height and orientation, over the start point.
    assert np.allclose(status.X_WStart.translation(), [0.49, 0.0, 0.3])
    assert supervisor.GetOutputPort(ports.EE_COMMAND_MODE).Eval(context) == EeCommandMode.HOLD
    # an older request's result is not this one's; the answer to this one is taken
    weak = TrainedNet(object(), {"val_accuracy": 0.5, "iterations": 10})
    supervisor.GetInputPort("train_result").FixValue(
        context, WorkResult(WorkStatus.DONE, asked.sequence - 1, 0.0, 0.05, weak))
    simulator.AdvanceTo(0.15)
    assert supervisor.GetOutputPort("status").Eval(context).phase == Phase.TRAIN
    supervisor.GetInputPort("train_result").FixValue(
        context, WorkResult(WorkStatus.DONE, asked.sequence, 0.0, 0.15, weak))
    simulator.AdvanceTo(0.25)
    status = supervisor.GetOutputPort("status").Eval(context)
    assert status.phase == Phase.WAIT_DEMO and "reached only 50%" in status.message  # turned down
    assert supervisor.GetOutputPort("model").Eval(context) is None


def _monitor_context(gripper_z, width=0.03):
    monitor = AttemptMonitor()
    simulator = Simulator(monitor)
    context = simulator.get_mutable_context()
    monitor.GetInputPort(ports.EE_POSE).FixValue(context, RigidTransform([0.5, 0.0, gripper_z]))
    monitor.GetInputPort(ports.GRIPPER_STATE).FixValue(context, [width, 0.0, 40.0])
    monitor.GetInputPort("activation").FixValue(context, GraspActivation())
    return monitor, simulator, context


def test_the_monitor_says_held_after_a_lift_with_the_fingers_stopped_and_a_servo_failure_fails():
    # the robot's own verdict: its gripper rose and held something (the object is the judge's)
    monitor, simulator, context = _monitor_context(0.10)
    status_port = monitor.GetInputPort("status")
    status_port.FixValue(context, ServoStatus(phase=ServoPhase.CLOSE, attempt=0))
    simulator.AdvanceTo(0.15)
    monitor.GetInputPort(ports.EE_POSE).FixValue(context, RigidTransform([0.5, 0.0, 0.20]))
    for phase in [ServoPhase.LIFT] * 3 + [ServoPhase.DONE] * 13:
        status_port.FixValue(context, ServoStatus(phase=phase, attempt=0))
        simulator.AdvanceTo(context.get_time() + 0.1)
    results = monitor.GetOutputPort("results").Eval(context)
    assert len(results) == 1 and results[0].outcome.success and results[0].attempt == 0
    assert results[0].outcome.lift_height == pytest.approx(0.10)
    assert results[0].as_dict()["reason"].startswith("held:")
    # The next attempt: the servo fails; the verdict carries its reason.
    status_port.FixValue(context, ServoStatus(phase=ServoPhase.FAILED, attempt=1, reason="lost object: gone"))
    simulator.AdvanceTo(context.get_time() + 0.1)
    results = monitor.GetOutputPort("results").Eval(context)
    assert len(results) == 2 and not results[1].outcome.success and results[1].as_dict()["reason"] == "lost object: gone"


@pytest.mark.slow
def test_one_diagram_demonstrates_trains_in_the_background_and_grasps_twice():
    scenario = Scenario(arm="panda", objects=[ObjectPlacement("small_box", pose=Pose([0.5, 0.0, 0.0], [0, 0, 20]))])
    config = SingleDemoConfig(train=TrainConfig(iterations=150, eval_every=50))
    built = build_single_demo_diagram(scenario, Trainer(config), config)
    runner = SingleDemoRunner(built, scenario)
    with pytest.raises(GraspDiagramError, match="demonstrate first"):
        runner.attempt("small_box")
    demo = runner.demonstrate("small_box")
    assert demo.extra["demo_lift_m"] > 0.03  # the demonstrator's own grasp worked
    assert runner.status.phase == Phase.TRAIN and runner.status.model is None  # no net yet, diagram running
    t_trained = runner.time
    info = runner.wait_trained()
    assert info["init"] == "scratch" and info["val_accuracy"] > 0.9
    assert runner.status.model is not None and runner.time > t_trained  # swapped in while it ran
    diagram_before = built.diagram
    for xyz, yaw in (([0.45, 0.06, 0.0], 70), ([0.53, -0.05, 0.0], -40)):
        result = runner.attempt("small_box", Pose(xyz, [0, 0, yaw]).to_rigid_transform())
        assert result.success and result.outcome.reason == "lifted and held", result.as_dict()  # the judge, on truth
        assert result.robot.outcome.success  # and the robot's own verdict agrees
        assert result.outcome.position_error < 0.02
    assert built.diagram is diagram_before and len(runner.results) == 2
    assert [r.attempt for r in runner.results] == [0, 1]


@pytest.mark.slow
def test_the_same_diagram_on_the_hardware_station_demonstrates_through_hwsim_over_lcm():
    """A rehearsal: the single-demo diagram built with hardware=True drives hwsim over an
    in-process LCM bus; the operator's demonstration lifts the object in hwsim's world. Both
    run on the simulation clock, so the scenario's real limits hold (50 ms status, 0.1 s
    expiry, 0.5 s camera) however slowly this machine runs the one process."""
    from graspdiagram.station.hardware.clock import SimulationClock

    limits = ("status_age_limit", "gripper_status_age_limit", "camera_age_limit", "command_expiry")
    scenario = Scenario(arm="panda", objects=[ObjectPlacement("small_box", pose=Pose([0.49, 0.0, 0.0], [0, 0, 0]))])
    rehearsal = build_rehearsal(scenario, "small_box")
    built = rehearsal.built
    assert type(built.station).__name__ == "HardwareStation"
    assert isinstance(built.station.clock, SimulationClock)
    real, used = scenario.hardware, built.station.scenario.hardware
    assert [getattr(used, f) for f in limits] == [getattr(real, f) for f in limits]  # not relaxed
    runner = rehearsal.runner(scenario)
    demo = runner.demonstrate("small_box", train=False)
    assert runner.fault == ""
    assert demo.extra["demo_lift_m"] > 0.03  # the commands reached hwsim's arm and gripper
    assert demo.hover_rgb.shape == (480, 640, 3) and demo.hover_rgb.std() > 5  # a frame over LCM, not blank
    assert demo.extra["hover_camera_height"] == pytest.approx(SingleDemoConfig.hover_camera_height, abs=0.01)
