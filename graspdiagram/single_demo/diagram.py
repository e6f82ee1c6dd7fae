"""The single-demo method (seed 001) as ONE Drake Diagram, built once from a scenario and
simulated for the whole run: demonstrate -> background training -> many grasp attempts.

    Inbox ─► SingleDemoSupervisor ─ee_pose_command, ee_twist_command, ee_command_mode,
      (Demonstrate, Attempt)  ▲ ▲      gripper_command─► station
                              │ └─results── AttemptMonitor ◄── station (ee_pose, gripper_state)
                  servo_*, status                ▲ status
    station color_image ─► GraspNetSystem ─activation─► SingleDemoServo ◄─attempt, motion─ supervisor
                           ▲ model ── supervisor ─train_request─► Trainer* ─train_result─► supervisor

The supervisor plays the operator's demonstration, takes the hover frame and the grasp pose,
asks the Trainer (* on a worker thread, graspdiagram/offload.py) while the diagram runs, hands
the trained network to the GraspNetSystem on its `model` port, and starts each attempt through
the servo's `attempt` input;
the AttemptMonitor says when each attempt is over and whether the gripper holds something (the
robot's own belief; whether the object rose is judged outside, by the harness, on the world's
true poses). The world outside (a scripted operator, a bench moving the object, a person) only
speaks into the Inbox; the diagram reads no simulator truth, in simulation or on hardware.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import Diagram, DiagramBuilder

from graspdiagram.control.servo import SingleDemoServo
from graspdiagram.errors import GraspDiagramError
from graspdiagram.inbox import Inbox
from graspdiagram.offload import OffloadConfig, Timing
from graspdiagram.perception.grasp_net_system import GraspNetSystem
from graspdiagram.scenario import Scenario
from graspdiagram.single_demo.monitor import AttemptMonitor, MonitorConfig
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.single_demo.supervisor import SingleDemoSupervisor, SupervisorConfig
from graspdiagram.single_demo.trainer import TRAINING_LATENCY_S, Trainer, trainer_system
from graspdiagram.station import ports
from graspdiagram.station.factory import make_station

COMMANDS = (ports.EE_POSE_COMMAND, ports.EE_TWIST_COMMAND, ports.EE_COMMAND_MODE, ports.GRIPPER_COMMAND)


@dataclass
class SingleDemoDiagram:
    """The built diagram and handles on its parts (for runners, benches and tests)."""

    diagram: Diagram
    station: Diagram
    supervisor: SingleDemoSupervisor
    grasp_net: GraspNetSystem
    servo: SingleDemoServo
    monitor: AttemptMonitor
    inbox: Inbox
    trainer: Trainer


def build_single_demo_diagram(scenario: Scenario, trainer: Trainer | None = None,
                              config: SingleDemoConfig = SingleDemoConfig(),
                              supervisor_config: SupervisorConfig = SupervisorConfig(),
                              monitor_config: MonitorConfig = MonitorConfig(),
                              meshcat=None, hardware: bool = False, lcm=None,
                              timing: Timing | None = None) -> SingleDemoDiagram:
    """The single-demo diagram for the scenario's arm, on the simulated station or (hardware=True)
    on the hardware station speaking on `lcm` (default: the scenario's bus). `timing`: when the
    training's result is visible (graspdiagram/offload.py; None: MODELLED in simulation,
    REALTIME on hardware)."""
    trainer = trainer or Trainer(config)
    timing = timing or (Timing.REALTIME if hardware else Timing.MODELLED)
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", make_station(
        scenario, meshcat, hardware=hardware, render_on_demand=not hardware, lcm=lcm))
    camera = station.wrist_camera
    if camera is None:
        raise GraspDiagramError("the single-demo servo needs the wrist camera; the scenario has none",
                                "add cameras: {wrist: {...}} to the scenario (or leave cameras out for the default)")
    # The net runs with as many torch threads as training has: a scale-out task holds fewer CPUs.
    grasp_net = builder.AddNamedSystem("grasp_net", GraspNetSystem(period=1.0 / camera.fps,
                                                                   threads=config.train.threads))
    builder.Connect(station.GetOutputPort(ports.COLOR_IMAGE), grasp_net.GetInputPort(ports.COLOR_IMAGE))
    servo = builder.AddNamedSystem("servo", SingleDemoServo((camera.width, camera.height), config.servo))
    builder.Connect(grasp_net.GetOutputPort("activation"), servo.GetInputPort("activation"))
    for name in (ports.EE_POSE, ports.CAMERA_POSE):
        builder.Connect(station.GetOutputPort(name), servo.GetInputPort(name))

    inbox = Inbox()
    supervisor = builder.AddNamedSystem("supervisor", SingleDemoSupervisor(
        inbox, scenario.arm, station.X_GC, station.arm.max_width, config.grasp_force, supervisor_config))
    training = builder.AddNamedSystem("trainer", trainer_system(
        trainer, supervisor_config.period, OffloadConfig(timing, TRAINING_LATENCY_S)))
    builder.Connect(supervisor.GetOutputPort("train_request"), training.GetInputPort("request"))
    builder.Connect(training.GetOutputPort("result"), supervisor.GetInputPort("train_result"))
    builder.Connect(supervisor.GetOutputPort("model"), grasp_net.GetInputPort("model"))
    for name in (ports.EE_POSE, ports.COLOR_IMAGE):
        builder.Connect(station.GetOutputPort(name), supervisor.GetInputPort(name))
    builder.Connect(servo.GetOutputPort("status"), supervisor.GetInputPort("servo_status"))
    for name in COMMANDS:
        builder.Connect(servo.GetOutputPort(name), supervisor.GetInputPort("servo_" + name))
        builder.Connect(supervisor.GetOutputPort(name), station.GetInputPort(name))
    for name in ("attempt", "motion"):
        builder.Connect(supervisor.GetOutputPort(name), servo.GetInputPort(name))

    monitor = builder.AddNamedSystem("monitor", AttemptMonitor(monitor_config))
    builder.Connect(servo.GetOutputPort("status"), monitor.GetInputPort("status"))
    builder.Connect(grasp_net.GetOutputPort("activation"), monitor.GetInputPort("activation"))
    for name in (ports.EE_POSE, ports.GRIPPER_STATE):
        builder.Connect(station.GetOutputPort(name), monitor.GetInputPort(name))
    builder.Connect(monitor.GetOutputPort("results"), supervisor.GetInputPort("results"))

    builder.ExportInput(station.GetInputPort(ports.FAULT_RESET), ports.FAULT_RESET)
    builder.ExportOutput(station.GetOutputPort(ports.FAULT), ports.FAULT)
    builder.ExportOutput(supervisor.GetOutputPort("status"), "status")
    builder.ExportOutput(monitor.GetOutputPort("results"), "results")
    builder.ExportOutput(servo.GetOutputPort("status"), "servo_status")
    diagram = builder.Build()
    diagram.set_name(f"single_demo_{scenario.arm}")
    return SingleDemoDiagram(diagram, station, supervisor, grasp_net, servo, monitor, inbox, trainer)
