"""The simulated station: MultibodyPlant + SceneGraph + wrist RGB-D camera + low-level control.

Built from the scenario's Drake configs: AddMultibodyPlant(plant_config), ApplyCameraConfig per
camera (graspdiagram.station.cameras), ApplyVisualizationConfig when a Meshcat is given.

Inside, from the exported command ports down:
  ee_pose/twist/mode -> CartesianTargetSource -> DifferentialInverseKinematicsIntegrator
    -> StateInterpolatorWithDiscreteDerivative -> plant desired state (implicit joint PD)
  plant state -> GravityCompensation -> plant actuation (feed-forward)
  gripper_command -> GripperServo -> plant desired state of finger 1 (finger 2 coupled)
"""

from __future__ import annotations

import copy
from functools import lru_cache

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
)
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import GetScopedFrameByName
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, StateInterpolatorWithDiscreteDerivative
from pydrake.systems.sensors import CameraConfig
from pydrake.visualization import ApplyVisualizationConfig

from graspdiagram.scenario import WRIST_CAMERA, Scenario, camera_named, validate
from graspdiagram.station import ports
from graspdiagram.station.arms import ArmSpec, arm_spec
from graspdiagram.station.cameras import NO_LCM_URL, add_camera, camera_intrinsics
from graspdiagram.station.cartesian import CartesianTargetSource
from graspdiagram.station.gripper import GripperServo
from graspdiagram.station.placement import resolve_placements
from graspdiagram.station.plant_systems import BlankCamera, FirstStepFlag, FramePose, GravityCompensation
from graspdiagram.station.robot_model import ArmInstances, add_arm, camera_frame, grasp_frame, make_control_plant
from graspdiagram.station.scene import add_kinematic_model, add_object, add_table, object_body

WRIST_CAMERA_FRAME = "wrist_camera_optical"  # the wrist camera's colour sensor frame C


def wrist_camera_config(scenario: Scenario, plant: MultibodyPlant, instances: ArmInstances) -> CameraConfig | None:
    """The scenario's wrist camera with its X_PB on the arm's camera mount frame (unless the
    scenario names another base frame); None without a wrist camera."""
    if WRIST_CAMERA not in scenario.cameras:
        return None
    config = camera_named(scenario, WRIST_CAMERA)
    if config.X_PB.base_frame is None:
        X_PB = copy.copy(config.X_PB)
        X_PB.base_frame = str(camera_frame(plant, instances).scoped_name())
        config.X_PB = X_PB
    return config


def add_wrist_camera_frame(plant: MultibodyPlant, instances: ArmInstances, config: CameraConfig | None):
    """Adds the frame C of the wrist camera's colour sensor (X_PB, then X_BC, from its base
    frame P) before Finalize; returns it, or the mount frame itself without a wrist camera."""
    if config is None:
        return camera_frame(plant, instances)
    parent = GetScopedFrameByName(plant, config.X_PB.base_frame)
    X_PC = config.X_PB.GetDeterministicValue().multiply(config.X_BC.GetDeterministicValue())
    return plant.AddFrame(FixedOffsetFrame(WRIST_CAMERA_FRAME, parent, X_PC, instances.gripper))


def camera_in_grasp_frame(scenario: Scenario) -> RigidTransform:
    """X_GC: the wrist camera's frame C in the grasp frame G (both fixed on the gripper), for
    the scenario's arm and wrist camera mounting, without building a station."""
    wrist = scenario.cameras.get(WRIST_CAMERA)
    return _camera_in_grasp_frame(scenario.arm, yaml_dump_typed(wrist) if wrist is not None else "")


@lru_cache(maxsize=8)
def _camera_in_grasp_frame(arm: str, wrist_yaml: str) -> RigidTransform:
    cameras = {WRIST_CAMERA: yaml_load_typed(schema=CameraConfig, data=wrist_yaml)} if wrist_yaml else {}
    scenario = Scenario(arm=arm, cameras=cameras)
    plant = MultibodyPlant(0.0)
    instances = add_arm(plant, arm_spec(arm), pd_gains=False)
    C = add_wrist_camera_frame(plant, instances, wrist_camera_config(scenario, plant, instances))
    plant.Finalize()
    return C.CalcPose(plant.CreateDefaultContext(), grasp_frame(plant, instances))


class NoFaults(LeafSystem):
    """The simulated station's fault port: always "" (fault_reset is accepted and ignored)."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorInputPort(ports.FAULT_RESET, 1)
        self.DeclareAbstractOutputPort(ports.FAULT, lambda: AbstractValue.Make(""), lambda context, output: None)


def differential_ik(control_plant: MultibodyPlant, frame_name: str, spec: ArmSpec, dt: float):
    """Drake's differential IK integrator for the frame `frame_name` of the arm-only control
    plant, within its joint limits (simulated and hardware stations use this one)."""
    params = DifferentialInverseKinematicsParameters(7, 7)
    # The control plant's only moving joints are the arm's 7 (fingers are welded there).
    joints = [control_plant.get_joint(i) for i in control_plant.GetJointIndices()]
    joints = [j for j in joints if j.num_velocities() == 1]
    q_lo = np.array([j.position_lower_limits()[0] for j in joints])
    q_hi = np.array([j.position_upper_limits()[0] for j in joints])
    v_max = np.array([j.velocity_upper_limits()[0] for j in joints])
    params.set_joint_position_limits((q_lo + 0.02, q_hi - 0.02))
    params.set_joint_velocity_limits((-0.8 * v_max, 0.8 * v_max))
    params.set_nominal_joint_position(np.asarray(spec.home_q))
    params.set_joint_centering_gain(0.02 * np.eye(7))
    return DifferentialInverseKinematicsIntegrator(control_plant, control_plant.GetFrameByName(frame_name), dt, params)


class SimStation(Diagram):
    """The simulated station for one scenario. Ports: see graspdiagram.station.ports."""

    def __init__(self, scenario: Scenario, meshcat=None, kinematic_models: dict[str, str] | None = None,
                 render_on_demand: bool = False, body_poses: bool = False):
        """kinematic_models: instance name -> model file of free bodies without gravity or
        collisions, posed by setting their state (a simulated person's hand); with any, or
        with body_poses, the station also exports the plant's `body_poses` (what a simulated
        tracker or judge reads). render_on_demand: the wrist camera renders
        when its images are read instead of at its frame rate (a diagram that looks now and then
        reads the frame of that instant, and no frame is rendered that nothing reads)."""
        super().__init__()
        self.render_on_demand = render_on_demand
        validate(scenario)
        self.scenario = scenario
        self.arm = spec = arm_spec(scenario.arm)
        placements = resolve_placements(scenario)
        initial_q = np.asarray(scenario.initial_q or spec.home_q, float)
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
        self.plant, self.scene_graph = plant, scene_graph
        add_table(plant, scenario.table)
        self.instances: ArmInstances = add_arm(plant, spec)
        self.objects = {}  # instance name -> model instance
        self.object_models = {p.instance: p.model for p in placements}  # instance name -> model
        for placement in placements:
            instance = add_object(plant, placement.model, placement.instance)
            plant.SetDefaultFloatingBaseBodyPose(object_body(plant, instance), placement.X_WO)
            self.objects[placement.instance] = instance
        self.kinematic = {name: add_kinematic_model(plant, path, name)
                          for name, path in (kinematic_models or {}).items()}
        self.wrist_camera = self._wrist_camera_config()
        self.X_GC = camera_in_grasp_frame(scenario)  # the wrist camera in the grasp frame
        self.camera_frame = self._add_wrist_camera_frame()
        plant.Finalize()
        plant.SetDefaultPositions(self.instances.arm, initial_q)
        open_q = 0.5 * spec.max_width - spec.pad_offset
        plant.SetDefaultPositions(self.instances.gripper, [open_q, open_q])
        self._filter_robot_self_collisions()

        self.grasp_frame = grasp_frame(plant, self.instances)
        self._add_arm_control(builder, spec, initial_q)
        self._add_gripper_control(builder, spec)
        self._add_cameras(builder)
        no_faults = builder.AddNamedSystem("no_faults", NoFaults())
        builder.ExportInput(no_faults.get_input_port(), ports.FAULT_RESET)
        builder.ExportOutput(no_faults.get_output_port(), ports.FAULT)
        if self.kinematic or body_poses:
            builder.ExportOutput(plant.get_body_poses_output_port(), ports.BODY_POSES)
        if meshcat is not None:
            ApplyVisualizationConfig(scenario.visualization, builder, plant=plant, scene_graph=scene_graph,
                                     meshcat=meshcat, lcm=DrakeLcm(NO_LCM_URL))
        builder.BuildInto(self)
        self.set_name(f"sim_station_{spec.name}")

    # -- construction helpers ------------------------------------------------------------
    def _filter_robot_self_collisions(self):
        """The arms' own links never collide with each other here (the real controllers guard
        against self-collision; the coarse collision shapes would touch at rest)."""
        plant, sg = self.plant, self.scene_graph
        bodies = plant.GetBodyIndices(self.instances.arm) + plant.GetBodyIndices(self.instances.gripper)
        fingers = [plant.GetJointByName(j, self.instances.gripper).child_body().index() for j in self.arm.finger_joints]
        geometry_ids = [g for b in bodies if b not in fingers for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))]
        sg.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(geometry_ids))
        )

    def _add_arm_control(self, builder, spec: ArmSpec, initial_q):
        plant, dt = self.plant, self.scenario.control_period
        self.control_plant = control_plant = make_control_plant(spec, initial_q)
        diff_ik = builder.AddNamedSystem("diff_ik", differential_ik(control_plant, self.grasp_frame.name(), spec, dt))
        target = builder.AddNamedSystem("cartesian_target", CartesianTargetSource(dt))
        ee_pose = builder.AddNamedSystem("ee_pose", FramePose(plant, self.grasp_frame, ports.EE_POSE))
        builder.Connect(plant.get_body_poses_output_port(), ee_pose.get_input_port())
        builder.Connect(ee_pose.get_output_port(), target.measured_pose_port())
        builder.Connect(target.get_output_port(), diff_ik.GetInputPort("X_AE_desired"))
        builder.Connect(plant.get_state_output_port(self.instances.arm), diff_ik.GetInputPort("robot_state"))
        flag = builder.AddNamedSystem("diff_ik_reset", FirstStepFlag(dt))
        builder.Connect(flag.get_output_port(), diff_ik.GetInputPort("use_robot_state"))
        interp = builder.AddNamedSystem(
            "desired_state", StateInterpolatorWithDiscreteDerivative(7, dt, suppress_initial_transient=True)
        )
        builder.Connect(diff_ik.get_output_port(), interp.get_input_port())
        builder.Connect(interp.get_output_port(), plant.get_desired_state_input_port(self.instances.arm))
        gravity = builder.AddNamedSystem("gravity_compensation", GravityCompensation(plant, self.instances.arm))
        builder.Connect(plant.get_state_output_port(), gravity.get_input_port())
        builder.Connect(gravity.get_output_port(), plant.get_actuation_input_port(self.instances.arm))
        builder.ExportInput(target.pose_command_port(), ports.EE_POSE_COMMAND)
        builder.ExportInput(target.twist_command_port(), ports.EE_TWIST_COMMAND)
        builder.ExportInput(target.mode_port(), ports.EE_COMMAND_MODE)
        builder.ExportOutput(plant.get_state_output_port(self.instances.arm), ports.ARM_STATE)
        builder.ExportOutput(ee_pose.get_output_port(), ports.EE_POSE)
        self.target_source = target

    def _add_gripper_control(self, builder, spec: ArmSpec):
        plant = self.plant
        servo = builder.AddNamedSystem(
            "gripper_servo",
            GripperServo(spec.max_width, spec.max_force, spec.finger_kp, spec.finger_kd, spec.pad_offset),
        )
        builder.Connect(plant.get_state_output_port(self.instances.gripper), servo.GetInputPort("finger_state"))
        builder.Connect(servo.GetOutputPort("finger_desired_state"), plant.get_desired_state_input_port(self.instances.gripper))
        zero = builder.AddNamedSystem("gripper_feedforward", ConstantVectorSource(np.zeros(1)))
        builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(self.instances.gripper))
        builder.ExportInput(servo.GetInputPort(ports.GRIPPER_COMMAND), ports.GRIPPER_COMMAND)
        builder.ExportOutput(servo.GetOutputPort(ports.GRIPPER_STATE), ports.GRIPPER_STATE)
        self.gripper_servo = servo

    def _wrist_camera_config(self) -> CameraConfig | None:
        return wrist_camera_config(self.scenario, self.plant, self.instances)

    def _add_wrist_camera_frame(self):
        return add_wrist_camera_frame(self.plant, self.instances, self.wrist_camera)

    def _add_cameras(self, builder):
        """Every camera of the scenario. The wrist camera feeds the station's color_image and
        depth_image ports (blank images without one); another camera NAME exports
        NAME_color_image, NAME_depth_image (and NAME_label_image where it renders labels)."""
        plant, sg = self.plant, self.scene_graph
        camera_pose = builder.AddNamedSystem("camera_pose", FramePose(plant, self.camera_frame, ports.CAMERA_POSE))
        builder.Connect(plant.get_body_poses_output_port(), camera_pose.get_input_port())
        builder.ExportOutput(camera_pose.get_output_port(), ports.CAMERA_POSE)
        self.camera_intrinsics = camera_intrinsics(self.wrist_camera) if self.wrist_camera is not None else None
        for name in self.scenario.cameras:
            config = self.wrist_camera if name == WRIST_CAMERA else camera_named(self.scenario, name)
            images = add_camera(builder, config, plant, sg,
                                sampled=not (self.render_on_demand and name == WRIST_CAMERA))
            prefix = "" if name == WRIST_CAMERA else f"{name}_"
            builder.ExportOutput(images.color, prefix + ports.COLOR_IMAGE)
            builder.ExportOutput(images.depth, prefix + ports.DEPTH_IMAGE)
            if images.label is not None:
                builder.ExportOutput(images.label, prefix + ports.LABEL_IMAGE)
        if self.wrist_camera is None:
            # Same ports, blank images: diagrams that never look still build without a camera.
            size = CameraConfig()
            blank = builder.AddNamedSystem("blank_camera", BlankCamera(size.width, size.height))
            builder.ExportOutput(blank.GetOutputPort(ports.COLOR_IMAGE), ports.COLOR_IMAGE)
            builder.ExportOutput(blank.GetOutputPort(ports.DEPTH_IMAGE), ports.DEPTH_IMAGE)

    # -- conveniences for tests, benchmarks and scripted operators ------------------------
    # `context` below is this station's own context (station.GetMyContextFromRoot(root)).
    def object_pose(self, context, instance_name: str) -> RigidTransform:
        plant_context = self.GetSubsystemContext(self.plant, context)
        body = object_body(self.plant, self.objects[instance_name])
        return self.plant.EvalBodyPoseInWorld(plant_context, body)

    def set_object_pose(self, context, instance_name: str, X_WO: RigidTransform) -> None:
        plant_context = self.GetMutableSubsystemContext(self.plant, context)
        body = object_body(self.plant, self.objects[instance_name])
        self.plant.SetFreeBodyPose(plant_context, body, X_WO)
        self.plant.SetFreeBodySpatialVelocity(plant_context, body, SpatialVelocity.Zero())

    def object_body(self, instance_name: str):
        return object_body(self.plant, self.objects[instance_name])
