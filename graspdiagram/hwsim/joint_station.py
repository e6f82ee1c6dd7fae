"""The simulated station with the arm driven by joint position targets (what a driver gets)."""

from __future__ import annotations

from pydrake.systems.primitives import StateInterpolatorWithDiscreteDerivative

from graspdiagram.station import ports
from graspdiagram.station.plant_systems import FramePose, GravityCompensation
from graspdiagram.station.sim_station import SimStation

ARM_POSITION_COMMAND = "arm_position_command"


class JointStation(SimStation):
    """SimStation whose arm takes `arm_position_command` (7 joint targets, smoothed into the
    plant's desired state) in place of the Cartesian command ports; gripper, cameras and the
    other outputs are the simulated station's."""

    def _add_arm_control(self, builder, spec, initial_q):
        plant, dt = self.plant, self.plant.time_step()
        interp = builder.AddNamedSystem(
            "desired_state", StateInterpolatorWithDiscreteDerivative(7, dt, suppress_initial_transient=True))
        builder.Connect(interp.get_output_port(), plant.get_desired_state_input_port(self.instances.arm))
        gravity = builder.AddNamedSystem("gravity_compensation", GravityCompensation(plant, self.instances.arm))
        builder.Connect(plant.get_state_output_port(), gravity.get_input_port())
        builder.Connect(gravity.get_output_port(), plant.get_actuation_input_port(self.instances.arm))
        ee_pose = builder.AddNamedSystem("ee_pose", FramePose(plant, self.grasp_frame, ports.EE_POSE))
        builder.Connect(plant.get_body_poses_output_port(), ee_pose.get_input_port())
        builder.ExportInput(interp.get_input_port(), ARM_POSITION_COMMAND)
        builder.ExportOutput(plant.get_state_output_port(self.instances.arm), ports.ARM_STATE)
        builder.ExportOutput(ee_pose.get_output_port(), ports.EE_POSE)
