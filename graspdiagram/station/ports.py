"""Port names and value layouts every station has, simulated or hardware, for either arm.

Inputs
  ee_pose_command   RigidTransform (abstract): desired grasp frame G in W.
  ee_twist_command  6-vector [wx, wy, wz, vx, vy, vz]: desired spatial velocity of G, in W,
                    about G's origin (Drake's SpatialVelocity order).
  ee_command_mode   EeCommandMode (abstract): which of the two commands drives the arm. Any of
                    these three may be left unconnected: with no mode, a connected pose
                    command wins over a connected twist command, and with neither the arm
                    holds where it is.
  gripper_command   2-vector [width (m), force (N)]: open/close to `width` pushing with at most
                    `force`.
  fault_reset       1-vector: a rising edge (0 -> 1) clears a latched hardware fault once every
                    check passes again (the simulated station has no faults to clear).
Outputs
  arm_state         2n-vector [q, v] of the arm's joints.
  ee_pose           RigidTransform (abstract): measured G in W.
  gripper_state     3-vector [width (m), width rate (m/s), force (N)].
  color_image       ImageRgba8U from the wrist camera.
  depth_image       ImageDepth32F (metres) from the wrist camera.
  camera_pose       RigidTransform (abstract): the wrist camera's optical frame C in W.
  fault             str (abstract): "" while all is well; on hardware, why the arm holds (stale
                    status, a stopped camera, a mode mismatch; latched until fault_reset).
Optional outputs (simulation, where the scenario's camera config asks for them)
  label_image       ImageLabel16I from the wrist camera (cameras.wrist.label: true).
  NAME_color_image, NAME_depth_image, NAME_label_image: the same for another camera NAME.
  body_poses        list[RigidTransform] of every plant body (a station with kinematic models:
                    the simulated person's hand; what a simulated tracker and judge read).
"""

from __future__ import annotations

import enum

EE_POSE_COMMAND = "ee_pose_command"
EE_TWIST_COMMAND = "ee_twist_command"
EE_COMMAND_MODE = "ee_command_mode"
GRIPPER_COMMAND = "gripper_command"
ARM_STATE = "arm_state"
EE_POSE = "ee_pose"
GRIPPER_STATE = "gripper_state"
COLOR_IMAGE = "color_image"
DEPTH_IMAGE = "depth_image"
CAMERA_POSE = "camera_pose"
LABEL_IMAGE = "label_image"
FAULT = "fault"
FAULT_RESET = "fault_reset"
BODY_POSES = "body_poses"

INPUTS = (EE_POSE_COMMAND, EE_TWIST_COMMAND, EE_COMMAND_MODE, GRIPPER_COMMAND, FAULT_RESET)
OUTPUTS = (ARM_STATE, EE_POSE, GRIPPER_STATE, COLOR_IMAGE, DEPTH_IMAGE, CAMERA_POSE, FAULT)


class EeCommandMode(enum.IntEnum):
    HOLD = 0
    POSE = 1
    TWIST = 2
