"""The simulated station: MultibodyPlant + SceneGraph + wrist RGB-D camera + low-level control.

Inside, from the exported command ports down:
  ee_pose/twist/mode -> CartesianTargetSource -> DifferentialInverseKinematicsIntegrator
    -> StateInterpolatorWithDiscreteDerivative -> plant desired state (implicit joint PD)
  plant state -> GravityCompensation -> plant actuation (feed-forward)
  gripper_command -> GripperServo -> plant desired state of finger 1 (finger 2 coupled)
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
)
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import JointActuatorIndex
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import StateInterpolatorWithDiscreteDerivative
from pydrake.systems.sensors import CameraConfig

from graspdiagram.scenario import Scenario, resolve_placements, validate
from graspdiagram.station import ports
from graspdiagram.station.arms import ArmSpec, arm_spec
from graspdiagram.station.cartesian import CartesianTargetSource
from graspdiagram.station.gripper import GripperServo
from graspdiagram.station.plant_systems import BlankCamera, FirstStepFlag, FramePose, GravityCompensation
from graspdiagram.station.robot_model import ArmInstances, add_arm, camera_frame, grasp_frame
from graspdiagram.station.scene import add_object, add_rgbd_camera, add_table, camera_intrinsics, object_body


def wrist_camera_config(scenario: Scenario) -> CameraConfig:
    cam = scenario.camera
    config = CameraConfig()
    config.name = "wrist"
    config.width, config.height = cam.width, cam.height
    config.focal = CameraConfig.FovDegrees(y=cam.fov_y_deg)
    config.fps = cam.fps
    config.z_near, config.z_far = cam.z_near, cam.z_far
    config.clipping_near = 0.01
    config.depth, config.label = True, cam.label
    return config


def make_control_plant(spec: ArmSpec, initial_q: np.ndarray) -> MultibodyPlant:
    """The arm alone (fingers welded shut), for differential IK on the grasp frame G."""
    plant = MultibodyPlant(0.0)
    instances = add_arm(plant, spec, pd_gains=False, couple_fingers=False)
    for index in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(index))
        if actuator.model_instance() == instances.gripper:
            plant.RemoveJointActuator(actuator)
    for joint_name in spec.finger_joints:
        joint = plant.GetJointByName(joint_name, instances.gripper)
        parent, child = joint.frame_on_parent(), joint.frame_on_child()
        plant.RemoveJoint(joint)
        plant.WeldFrames(parent, child, RigidTransform())
    plant.Finalize()
    plant.SetDefaultPositions(initial_q)
    return plant


class SimStation(Diagram):
    """The simulated station for one scenario. Ports: see graspdiagram.station.ports."""

    def __init__(self, scenario: Scenario, meshcat=None):
        super().__init__()
        validate(scenario)
        self.scenario = scenario
        self.arm = spec = arm_spec(scenario.arm)
        initial_q = np.asarray(scenario.initial_q or spec.home_q, float)
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(
            time_step=scenario.time_step,
            discrete_contact_approximation="lagged",
            contact_model=scenario.contact_model,
        )
        plant, scene_graph = AddMultibodyPlant(config, builder)
        self.plant, self.scene_graph = plant, scene_graph
        add_table(plant, scenario.table)
        self.instances: ArmInstances = add_arm(plant, spec)
        self.objects = {}
        for instance_name, model, X_WO in resolve_placements(scenario):
            instance = add_object(plant, model, instance_name)
            plant.SetDefaultFloatingBaseBodyPose(object_body(plant, instance), X_WO)
            self.objects[instance_name] = instance
        plant.Finalize()
        plant.SetDefaultPositions(self.instances.arm, initial_q)
        open_q = 0.5 * spec.max_width - spec.pad_offset
        plant.SetDefaultPositions(self.instances.gripper, [open_q, open_q])
        self._filter_robot_self_collisions()

        self.grasp_frame = grasp_frame(plant, self.instances)
        self.camera_frame = camera_frame(plant, self.instances)
        self._add_arm_control(builder, spec, initial_q)
        self._add_gripper_control(builder, spec)
        self._add_camera(builder)
        if meshcat is not None:
            params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=scenario.visualization_period)
            MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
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
        G_control = control_plant.GetFrameByName(self.grasp_frame.name())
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
        diff_ik = builder.AddNamedSystem(
            "diff_ik", DifferentialInverseKinematicsIntegrator(control_plant, G_control, dt, params)
        )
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
        zero = builder.AddNamedSystem("gripper_feedforward", _zeros(1))
        builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(self.instances.gripper))
        builder.ExportInput(servo.GetInputPort(ports.GRIPPER_COMMAND), ports.GRIPPER_COMMAND)
        builder.ExportOutput(servo.GetOutputPort(ports.GRIPPER_STATE), ports.GRIPPER_STATE)
        self.gripper_servo = servo

    def _add_camera(self, builder):
        plant, sg = self.plant, self.scene_graph
        self.camera_config = config = wrist_camera_config(self.scenario)
        self.camera_intrinsics = camera_intrinsics(config)
        camera_pose = builder.AddNamedSystem("camera_pose", FramePose(plant, self.camera_frame, ports.CAMERA_POSE))
        builder.Connect(plant.get_body_poses_output_port(), camera_pose.get_input_port())
        builder.ExportOutput(camera_pose.get_output_port(), ports.CAMERA_POSE)
        body = self.camera_frame.body()
        frame_id = plant.GetBodyFrameIdOrThrow(body.index())
        if self.scenario.camera.enabled:
            sensor = add_rgbd_camera(builder, sg, frame_id, self.camera_frame.GetFixedPoseInBodyFrame(), config)
            builder.ExportOutput(sensor.color_image_output_port(), ports.COLOR_IMAGE)
            builder.ExportOutput(sensor.depth_image_32F_output_port(), ports.DEPTH_IMAGE)
            if config.label:
                builder.ExportOutput(sensor.label_image_output_port(), "label_image")
        else:
            # Same ports, blank images: diagrams that never look still build without a camera.
            blank = builder.AddNamedSystem("blank_camera", BlankCamera(config.width, config.height))
            builder.ExportOutput(blank.GetOutputPort(ports.COLOR_IMAGE), ports.COLOR_IMAGE)
            builder.ExportOutput(blank.GetOutputPort(ports.DEPTH_IMAGE), ports.DEPTH_IMAGE)
        self.camera_sensor = sensor if self.scenario.camera.enabled else None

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
        self.plant.SetFreeBodySpatialVelocity(body, _zero_velocity(), plant_context)

    def object_body(self, instance_name: str):
        return object_body(self.plant, self.objects[instance_name])


def _zero_velocity():
    from pydrake.multibody.math import SpatialVelocity

    return SpatialVelocity.Zero()


def _zeros(size: int):
    from pydrake.systems.primitives import ConstantVectorSource

    return ConstantVectorSource(np.zeros(size))
