"""The single-demonstration pipeline: demonstrate, train, grasp (seed 001).

    demo = record_demonstration(scenario, "mug")            # scripted operator in simulation
    net, result = train_for_demonstration(demo, earlier)    # seconds; Reptile init if earlier
    attempt = attempt_grasp(scenario_moved, "mug", net, demo)

Each step builds its own diagram around the same station; a Meshcat passed in shows them all.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.control.servo import DemoMotion, Phase, ServoConfig, SingleDemoServo
from graspdiagram.control.waypoints import (
    Waypoint,
    WaypointPlayer,
    nearest_grasp_flip,
    offset_along_world_z,
)
from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.grasp_dataset import DatasetConfig, make_crop_set
from graspdiagram.learning.grasp_net import GraspNet, GraspNetConfig
from graspdiagram.learning.grasp_train import TrainConfig, TrainResult, train_grasp_net
from graspdiagram.learning.reptile import ReptileConfig, reptile_init
from graspdiagram.perception.grasp_net_system import GraspNetSystem, ModelSlot, analyse
from graspdiagram.scenario import Scenario
from graspdiagram.station import ports
from graspdiagram.station.arms import arm_spec
from graspdiagram.station.factory import make_station
from graspdiagram.station.grasp_check import GraspOutcome, GraspRecorder, judge_grasp
from graspdiagram.station.ik import solve_grasp_frame_ik
from graspdiagram.station.objects import object_info
from graspdiagram.station.placement import model_of_instance
from graspdiagram.station.sim_station import camera_in_grasp_frame
from graspdiagram.station.simulator import make_simulator
from graspdiagram.values import Demonstration


@dataclass(frozen=True)
class SingleDemoConfig:
    hover_camera_height: float = 0.35  # m above the table, where the operator frames the object
    grasp_force: float = 40.0  # N
    dataset: DatasetConfig = DatasetConfig()
    validation: DatasetConfig = DatasetConfig(positives=256, negatives=256)
    train: TrainConfig = TrainConfig()
    reptile: ReptileConfig = ReptileConfig()
    net: GraspNetConfig = GraspNetConfig()
    servo: ServoConfig = ServoConfig()
    hold_after_lift: float = 1.0  # s the lifted object must stay up


def hover_pose_over(X_WG_grasp: RigidTransform, X_GC: RigidTransform, camera_height: float) -> RigidTransform:
    """G, oriented as for the grasp, with the camera `camera_height` above the table and its
    optical axis through the grasp point (the object centred in the frame)."""
    p_target = X_WG_grasp.translation()
    R_WG = X_WG_grasp.rotation()
    p_WC = np.array([p_target[0], p_target[1], camera_height])
    p_WG = p_WC - R_WG.matrix() @ X_GC.translation()
    return RigidTransform(R_WG, p_WG)


def _connect(builder, source, station, names):
    for name in names:
        builder.Connect(source.GetOutputPort(name), station.GetInputPort(name))


def record_demonstration(
    scenario: Scenario, instance: str, config: SingleDemoConfig = SingleDemoConfig(), meshcat=None,
    X_OG: np.ndarray | None = None,
) -> Demonstration:
    """A scripted kinesthetic demonstration: frame the object from the hover pose, record the
    camera frame there, descend, grasp, lift, put it back, return. Returns the record (the
    hover and grasp poses measured in simulation)."""
    model = model_of_instance(scenario, instance)
    if X_OG is None:
        X_OG = object_info(model).X_OG_reference()
        if X_OG is None:
            raise GraspDiagramError(f"object '{model}' has no reference grasp for the scripted operator", "add reference_grasp to its object.yaml, or pass X_OG")
    station = make_station(scenario, meshcat=meshcat)
    probe = station.CreateDefaultContext()
    X_WG0 = station.GetOutputPort(ports.EE_POSE).Eval(probe)
    X_GC = camera_in_grasp_frame(scenario)
    X_WO = station.object_pose(probe, instance)
    X_WG_grasp = nearest_grasp_flip(X_WO.multiply(RigidTransform(X_OG)), X_WG0)
    X_WG_hover = hover_pose_over(X_WG_grasp, X_GC, config.hover_camera_height)
    w_open = station.arm.max_width
    f = config.grasp_force
    waypoints = [
        Waypoint(3.0, X_WG_hover, w_open, f, "hover"),
        Waypoint(1.0, X_WG_hover, w_open, f, "frame"),  # still: the frame is taken at its end
        Waypoint(2.5, X_WG_grasp, w_open, f, "descend"),
        Waypoint(1.2, X_WG_grasp, 0.0, f, "close"),
        Waypoint(1.5, offset_along_world_z(X_WG_grasp, 0.05), 0.0, f, "lift"),
        Waypoint(1.5, X_WG_grasp, 0.0, f, "lower"),
        Waypoint(1.0, X_WG_grasp, w_open, f, "release"),
        Waypoint(2.0, X_WG_hover, w_open, f, "retreat"),
    ]
    builder = DiagramBuilder()
    builder.AddSystem(station)
    player = builder.AddSystem(WaypointPlayer(waypoints))
    _connect(builder, player, station, [ports.EE_POSE_COMMAND, ports.GRIPPER_COMMAND])
    simulator = make_simulator(builder.Build(), scenario, watched=meshcat is not None)
    context = station.GetMyContextFromRoot(simulator.get_context())
    simulator.AdvanceTo(player.segment_end("frame"))
    frame = station.GetOutputPort(ports.COLOR_IMAGE).Eval(context).data[:, :, :3].copy()
    # Eval returns the cached value itself: copy what must outlive the next step.
    X_WHover = RigidTransform(station.GetOutputPort(ports.EE_POSE).Eval(context))
    simulator.AdvanceTo(player.segment_end("close"))
    X_WGrasp = RigidTransform(station.GetOutputPort(ports.EE_POSE).Eval(context))
    lifted_z0 = station.object_pose(context, instance).translation()[2]
    simulator.AdvanceTo(player.segment_end("lift"))
    lifted = station.object_pose(context, instance).translation()[2] - lifted_z0
    simulator.AdvanceTo(player.end_time())
    return Demonstration(
        object_name=model,
        arm=scenario.arm,
        X_WHover=X_WHover.GetAsMatrix4(),
        X_WGrasp=X_WGrasp.GetAsMatrix4(),
        gripper_width=0.0,
        gripper_force=f,
        hover_rgb=frame,
        recorded_at=time.time(),
        extra={"operator": "scripted", "X_WO": X_WO.GetAsMatrix4().tolist(), "demo_lift_m": float(lifted),
               "instance": instance, "hover_camera_height": config.hover_camera_height},
    )


def crop_sets(demo: Demonstration, earlier: list[Demonstration], config: SingleDemoConfig, seed: int = 0):
    """(train, validation) crop sets: this demo's frame, other objects' frames as negatives."""
    others = [d.hover_rgb for d in earlier if d.object_name != demo.object_name]
    train = make_crop_set(demo.hover_rgb, others, config.dataset, seed=seed)
    val = make_crop_set(demo.hover_rgb, others, config.validation, seed=seed + 10_000)
    return train, val


def reptile_tasks(demos: list[Demonstration], exclude: str = "", seed: int = 0) -> list:
    """One small crop set per demonstration of another object (Reptile's tasks)."""
    frames = [d.hover_rgb for d in demos]
    return [make_crop_set(d.hover_rgb, frames[:i] + frames[i + 1:], DatasetConfig(positives=512, negatives=512), seed=seed + i)
            for i, d in enumerate(demos) if d.object_name != exclude]


def meta_init_for(demos: list[Demonstration], config: SingleDemoConfig = SingleDemoConfig(), seed: int = 0,
                  exclude: str = "") -> dict | None:
    """The Reptile initialisation learned on these demonstrations (None without any). It
    depends only on earlier demonstrations, so it can be computed before the next object
    arrives (the demo session does it in the background)."""
    tasks = reptile_tasks(demos, exclude, seed)
    return reptile_init(tasks, replace_seed(config.reptile, seed), config.net) if tasks else None


def train_for_demonstration(
    demo: Demonstration,
    earlier: list[Demonstration] = (),
    config: SingleDemoConfig = SingleDemoConfig(),
    seed: int = 0,
    on_progress=None,
    meta_init: dict | None = None,
) -> tuple[GraspNet, TrainResult, dict]:
    """Trains the grasp network for one demonstration: 2000 iterations from scratch, or from a
    Reptile initialisation (given as `meta_init`, else learned here from the earlier
    demonstrations of other objects) and half the iterations."""
    start = time.perf_counter()
    others = [d for d in earlier if d.object_name != demo.object_name]
    train, val = crop_sets(demo, others, config, seed)
    meta_seconds = 0.0
    if meta_init is None and others:
        meta_start = time.perf_counter()
        meta_init = meta_init_for(others, config, seed)
        meta_seconds = time.perf_counter() - meta_start
    iterations = config.train.iterations // 2 if meta_init is not None else config.train.iterations
    train_config = dataclasses.replace(config.train, iterations=iterations, seed=seed)
    train_start = time.perf_counter()
    net, result = train_grasp_net(train, val, train_config, config.net, meta_init, on_progress=on_progress)
    info = {
        "demo_id": demo.id,
        "object": demo.object_name,
        "init": "reptile" if meta_init is not None else "scratch",
        "earlier_demos": len(others),
        "iterations": result.iterations,
        "max_iterations": iterations,
        "stopped_early": result.stopped_early,
        # What a new object costs once the Reptile initialisation exists (datasets + training).
        "train_seconds": time.perf_counter() - start - meta_seconds,
        "network_seconds": time.perf_counter() - train_start,
        "reptile_seconds": meta_seconds,
        "val_accuracy": result.final_accuracy,
        "seed": seed,
    }
    return net, result, info


def replace_seed(config: ReptileConfig, seed: int) -> ReptileConfig:
    return replace(config, seed=seed)


@dataclass
class AttemptResult:
    outcome: GraspOutcome
    phase: str
    reason: str
    servo_seconds: float | None
    frame_ms: list[float] = field(default_factory=list)
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0

    def as_dict(self) -> dict:
        return {
            "success": self.outcome.success,
            "reason": self.reason if self.phase == Phase.FAILED.value else self.outcome.reason,
            "phase": self.phase,
            "lift_height": self.outcome.lift_height,
            "held_seconds": self.outcome.held_seconds,
            "position_error": self.outcome.position_error,
            "angle_error": self.outcome.angle_error,
            "servo_seconds": self.servo_seconds,
            "sim_seconds": self.sim_seconds,
            "wall_seconds": self.wall_seconds,
        }


def demo_motion(demo: Demonstration, net: GraspNet, open_width: float) -> DemoMotion:
    """The demonstrated hover -> grasp motion, and where `net` sees the object in the
    demonstration's hover frame (the servo's target)."""
    X_WHover = RigidTransform(demo.X_WHover)
    X_WGrasp = RigidTransform(demo.X_WGrasp)
    reference = analyse(net, demo.hover_rgb)
    return DemoMotion(
        X_HoverGrasp=X_WHover.inverse().multiply(X_WGrasp).GetAsMatrix4(),
        grasp_width=demo.gripper_width,
        grasp_force=demo.gripper_force,
        open_width=open_width,
        target_uv=tuple(float(x) for x in reference.peak_uv),
        target_angle=reference.angle,
    )


def build_attempt_diagram(scenario: Scenario, net: GraspNet, motion: DemoMotion,
                          config: SingleDemoConfig = SingleDemoConfig(), meshcat=None):
    """The single-demo diagram of one attempt: station -> GraspNetSystem (the net in a ModelSlot)
    -> SingleDemoServo -> station. Returns (diagram, station, grasp_net, servo)."""
    station = make_station(scenario, meshcat=meshcat)
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station)
    camera = station.wrist_camera
    if camera is None:
        raise GraspDiagramError("the single-demo servo needs the wrist camera; the scenario has none",
                                "add cameras: {wrist: {...}} to the scenario (or leave cameras out for the default)")
    # The net runs with as many torch threads as training had: a scale-out task holds fewer CPUs.
    grasp_net = builder.AddNamedSystem("grasp_net", GraspNetSystem(ModelSlot(net), period=1.0 / camera.fps,
                                                                   threads=config.train.threads))
    builder.Connect(station.GetOutputPort(ports.COLOR_IMAGE), grasp_net.GetInputPort(ports.COLOR_IMAGE))
    image_size = (camera.width, camera.height)
    servo = builder.AddNamedSystem("servo", SingleDemoServo(motion, image_size, config.servo))
    builder.Connect(grasp_net.GetOutputPort("activation"), servo.GetInputPort("activation"))
    builder.Connect(station.GetOutputPort(ports.EE_POSE), servo.GetInputPort(ports.EE_POSE))
    builder.Connect(station.GetOutputPort(ports.CAMERA_POSE), servo.GetInputPort(ports.CAMERA_POSE))
    _connect(builder, servo, station, [ports.EE_POSE_COMMAND, ports.EE_TWIST_COMMAND, ports.EE_COMMAND_MODE, ports.GRIPPER_COMMAND])
    diagram = builder.Build()
    diagram.set_name(f"single_demo_{scenario.arm}")
    return diagram, station, grasp_net, servo


def attempt_grasp(
    scenario: Scenario,
    instance: str,
    net: GraspNet,
    demo: Demonstration,
    config: SingleDemoConfig = SingleDemoConfig(),
    meshcat=None,
    start_xy: tuple[float, float] | None = None,
    time_limit: float = 60.0,
) -> AttemptResult:
    """Starting at the demonstrated hover height and orientation with the camera above
    `start_xy` (default: the workspace centre), servo to the object with the trained network,
    replay the demonstrated grasp, lift, and judge it."""
    model = model_of_instance(scenario, instance)
    ws = scenario.placement.workspace
    xy = start_xy if start_xy is not None else (float(np.mean(ws.x)), float(np.mean(ws.y)))
    X_WHover = RigidTransform(demo.X_WHover)
    camera_height = demo.extra.get("hover_camera_height", config.hover_camera_height)
    look_at = RigidTransform(X_WHover.rotation(), [xy[0], xy[1], 0.0])
    X_WStart = hover_pose_over(look_at, camera_in_grasp_frame(scenario), camera_height)
    scenario = dataclasses.replace(scenario, initial_q=list(solve_grasp_frame_ik(scenario.arm, X_WStart)))
    diagram, station, grasp_net, servo = build_attempt_diagram(scenario, net, demo_motion(
        demo, net, arm_spec(scenario.arm).max_width), config, meshcat)
    simulator = make_simulator(diagram, scenario, watched=meshcat is not None)
    root = simulator.get_mutable_context()
    servo.GetInputPort("attempt").FixValue(servo.GetMyMutableContextFromRoot(root), 0)
    context = station.GetMyContextFromRoot(root)
    servo_context = servo.GetMyContextFromRoot(root)
    net_context = grasp_net.GetMyContextFromRoot(root)
    start_wall = time.perf_counter()
    simulator.AdvanceTo(0.2)  # let objects settle
    recorder = GraspRecorder(z_rest=station.object_pose(context, instance).translation()[2])
    frame_ms, last_frame = [], -1.0
    X_OG_executed = None
    t, done_at = root.get_time(), None
    while t < time_limit:
        t += 0.1
        simulator.AdvanceTo(t)
        status = servo.GetOutputPort("status").Eval(servo_context)
        activation = grasp_net.GetOutputPort("activation").Eval(net_context)
        if activation.valid and activation.frame_time != last_frame:
            frame_ms.append(activation.forward_ms)
            last_frame = activation.frame_time
        if status.phase in (Phase.CLOSE, Phase.LIFT, Phase.DONE):
            width = station.GetOutputPort(ports.GRIPPER_STATE).Eval(context)[0]
            recorder.sample(t, station.object_pose(context, instance), width)
            if X_OG_executed is None and status.phase == Phase.LIFT:
                X_WG = station.GetOutputPort(ports.EE_POSE).Eval(context)
                X_OG_executed = station.object_pose(context, instance).inverse().multiply(X_WG).GetAsMatrix4()
        if status.phase == Phase.FAILED:
            break
        if status.phase == Phase.DONE:
            done_at = t if done_at is None else done_at
            if t - done_at >= config.hold_after_lift:
                break
    status = servo.GetOutputPort("status").Eval(servo_context)
    X_OG_ref = object_info(model).X_OG_reference()
    outcome = judge_grasp(recorder, X_OG_executed=X_OG_executed, X_OG_reference=X_OG_ref)
    if status.phase == Phase.FAILED:
        outcome = GraspOutcome(False, status.reason, outcome.lift_height, outcome.held_seconds)
    elif status.phase != Phase.DONE:
        outcome = GraspOutcome(False, f"attempt timed out in phase {status.phase.value}", outcome.lift_height, outcome.held_seconds)
    servo_seconds = status.converged_at - status.attempt_start if status.converged_at is not None else None
    return AttemptResult(outcome, status.phase.value, status.reason, servo_seconds, frame_ms,
                         root.get_time(), time.perf_counter() - start_wall)
