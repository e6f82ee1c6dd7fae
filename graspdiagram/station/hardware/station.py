"""HardwareStation: the simulated station's ports, driving a real arm over LCM.

  ee_pose/twist/mode -> HoldableTargetSource -> DifferentialInverseKinematicsIntegrator (the
    simulated station's, on the arm-only control plant) -> CommandGate (joint, velocity and
    workspace limits; frozen while holding) -> the arm's command messages
  the arm's status messages -> arm_state -> ee_pose, camera_pose (the control plant's
    kinematics and the scenario's calibrated camera mount)
  gripper_command -> (latched while holding) -> lcmt_schunk_wsg_command; status -> gripper_state
  lcmt_image_array per camera -> color_image, depth_image (NAME_... for camera NAME)
  FaultMonitor watches every stream: fault (str) and the hold; fault_reset clears a fault.

Ports: see graspdiagram.station.ports (identical to SimStation's for the same scenario).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.sensors import CameraConfig

from graspdiagram.scenario import WRIST_CAMERA, HardwareConfig, Scenario, camera_named, validate
from graspdiagram.station import ports
from graspdiagram.station.arms import arm_spec
from graspdiagram.station.cameras import camera_intrinsics
from graspdiagram.station.hardware.bus import Channels, channels_for, make_lcm
from graspdiagram.station.hardware.camera import add_lcm_camera
from graspdiagram.station.hardware.clock import Clock, clock_for
from graspdiagram.station.hardware.command_gate import CommandGate, HoldableTargetSource, JointLimits, joint_limits
from graspdiagram.station.hardware.gen3 import add_gen3_link
from graspdiagram.station.hardware.gripper import add_wsg_gripper_link
from graspdiagram.station.hardware.panda import add_panda_link
from graspdiagram.station.hardware.watchdog import FaultMonitor
from graspdiagram.station.plant_systems import BlankCamera
from graspdiagram.station.robot_model import GRASP_FRAME, make_control_plant
from graspdiagram.station.sim_station import camera_in_grasp_frame, differential_ik


def _panda(builder, lcm, channels: Channels, config: HardwareConfig, period: float, limits: JointLimits, clock: Clock):
    return add_panda_link(builder, lcm, channels.arm_command, channels.arm_status, config.status_age_limit, period,
                          clock)


def _gen3(builder, lcm, channels: Channels, config: HardwareConfig, period: float, limits: JointLimits, clock: Clock):
    return add_gen3_link(builder, lcm, channels.arm_command, channels.arm_status, config.status_age_limit, period,
                         limits.v_max, clock)


ARM_LINKS = {"panda": _panda, "gen3": _gen3}


class ArmKinematics(LeafSystem):
    """arm_state -> ee_pose (G in W) and camera_pose (G times the camera mount X_GC)."""

    def __init__(self, control_plant, X_GC: RigidTransform):
        super().__init__()
        self._plant = control_plant
        self._plant_context = control_plant.CreateDefaultContext()
        self._G = control_plant.GetFrameByName(GRASP_FRAME)
        self._X_GC = X_GC
        self._state = self.DeclareVectorInputPort(ports.ARM_STATE, 14)
        self.DeclareAbstractOutputPort(ports.EE_POSE, lambda: AbstractValue.Make(RigidTransform()),
                                       lambda c, o: o.set_value(self._X_WG(c)))
        self.DeclareAbstractOutputPort(ports.CAMERA_POSE, lambda: AbstractValue.Make(RigidTransform()),
                                       lambda c, o: o.set_value(self._X_WG(c).multiply(self._X_GC)))

    def _X_WG(self, context) -> RigidTransform:
        self._plant.SetPositions(self._plant_context, np.asarray(self._state.Eval(context)[:7]))
        return self._G.CalcPoseInWorld(self._plant_context)


class HardwareStation(Diagram):
    """The hardware station for one scenario. `lcm`: the bus (default: scenario.hardware's);
    `clock`: what stamps the commands and judges freshness (default: the scenario's,
    clock_for(scenario.hardware); tests give their own)."""

    def __init__(self, scenario: Scenario, lcm=None, clock: Clock | None = None):
        super().__init__()
        validate(scenario)
        self.scenario = scenario
        self.arm = spec = arm_spec(scenario.arm)
        config = scenario.hardware
        self.clock = clock = clock if clock is not None else clock_for(config)
        self.lcm = lcm if lcm is not None else make_lcm(config)
        self.channels = channels = channels_for(spec.name, config)
        dt = scenario.control_period
        builder = DiagramBuilder()
        builder.AddNamedSystem("lcm_interface", LcmInterfaceSystem(self.lcm))
        self.control_plant = control_plant = make_control_plant(spec, np.asarray(scenario.initial_q or spec.home_q))
        limits = joint_limits(control_plant, config.limits)
        arm = ARM_LINKS[spec.name](builder, self.lcm, channels, config, dt, limits, clock)
        self.command_gaps = arm.command_gaps  # how evenly the arm's commands go out (wall clock)
        gripper = add_wsg_gripper_link(builder, self.lcm, spec, channels.gripper_command, channels.gripper_status,
                                       config.gripper_status_age_limit)
        cameras = {name: add_lcm_camera(builder, self.lcm, name, channels.camera(name), config.camera_age_limit)
                   for name in scenario.cameras}
        self.monitor = monitor = builder.AddNamedSystem("fault_monitor", FaultMonitor(
            [arm.stream, gripper.stream], [c.stream for c in cameras.values()], config.check_period, clock))
        builder.Connect(arm.status, monitor.GetInputPort(arm.stream.name))
        builder.Connect(gripper.status, monitor.GetInputPort(gripper.stream.name))
        for camera in cameras.values():
            builder.Connect(camera.frames, monitor.GetInputPort(camera.stream.name))
        holding = monitor.GetOutputPort("holding")
        self.faults = monitor.faults  # each latched fault, put down to the diagram or the peer

        X_GC = config.camera_mount.to_rigid_transform() if config.camera_mount is not None else camera_in_grasp_frame(scenario)
        # What the simulated station says of its wrist camera, for the diagrams around either.
        self.X_GC = X_GC
        self.wrist_camera = camera_named(scenario, WRIST_CAMERA) if WRIST_CAMERA in scenario.cameras else None
        self.camera_intrinsics = camera_intrinsics(self.wrist_camera) if self.wrist_camera is not None else None
        kinematics = builder.AddNamedSystem("arm_kinematics", ArmKinematics(control_plant, X_GC))
        builder.Connect(arm.arm_state, kinematics.get_input_port())
        self.target_source = target = builder.AddNamedSystem("cartesian_target", HoldableTargetSource(dt))
        builder.Connect(kinematics.GetOutputPort(ports.EE_POSE), target.measured_pose_port())
        diff_ik = builder.AddNamedSystem("diff_ik", differential_ik(control_plant, GRASP_FRAME, spec, dt))
        builder.Connect(target.get_output_port(), diff_ik.GetInputPort("X_AE_desired"))
        builder.Connect(arm.arm_state, diff_ik.GetInputPort("robot_state"))
        self.gate = gate = builder.AddNamedSystem("command_gate", CommandGate(control_plant, GRASP_FRAME, config.limits, dt))
        builder.Connect(diff_ik.get_output_port(), gate.GetInputPort("q_desired"))
        builder.Connect(arm.arm_state, gate.GetInputPort(ports.ARM_STATE))
        builder.Connect(holding, gate.GetInputPort("holding"))
        builder.Connect(gate.GetOutputPort("use_robot_state"), diff_ik.GetInputPort("use_robot_state"))
        builder.Connect(gate.GetOutputPort("resetting"), target.holding_port())
        arm.connect_commands(gate, holding)
        builder.Connect(holding, gripper.holding)

        # Exported in the simulated station's order.
        builder.ExportInput(target.pose_command_port(), ports.EE_POSE_COMMAND)
        builder.ExportInput(target.twist_command_port(), ports.EE_TWIST_COMMAND)
        builder.ExportInput(target.mode_port(), ports.EE_COMMAND_MODE)
        builder.ExportOutput(arm.arm_state, ports.ARM_STATE)
        builder.ExportOutput(kinematics.GetOutputPort(ports.EE_POSE), ports.EE_POSE)
        builder.ExportInput(gripper.command, ports.GRIPPER_COMMAND)
        builder.ExportOutput(gripper.gripper_state, ports.GRIPPER_STATE)
        builder.ExportOutput(kinematics.GetOutputPort(ports.CAMERA_POSE), ports.CAMERA_POSE)
        for name, camera in cameras.items():
            prefix = "" if name == WRIST_CAMERA else f"{name}_"
            builder.ExportOutput(camera.color, prefix + ports.COLOR_IMAGE)
            builder.ExportOutput(camera.depth, prefix + ports.DEPTH_IMAGE)
            if scenario.cameras[name].label:
                builder.ExportOutput(camera.label, prefix + ports.LABEL_IMAGE)
        if WRIST_CAMERA not in cameras:
            size = CameraConfig()
            blank = builder.AddNamedSystem("blank_camera", BlankCamera(size.width, size.height))
            builder.ExportOutput(blank.GetOutputPort(ports.COLOR_IMAGE), ports.COLOR_IMAGE)
            builder.ExportOutput(blank.GetOutputPort(ports.DEPTH_IMAGE), ports.DEPTH_IMAGE)
        builder.ExportInput(monitor.GetInputPort(ports.FAULT_RESET), ports.FAULT_RESET)
        builder.ExportOutput(monitor.GetOutputPort(ports.FAULT), ports.FAULT)
        builder.BuildInto(self)
        self.set_name(f"hardware_station_{spec.name}")
