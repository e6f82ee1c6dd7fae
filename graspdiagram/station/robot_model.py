"""Adds an arm and its gripper to a MultibodyPlant (actuators, PD gains); the arm-only control plant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, ModelInstanceIndex, PdControllerGains

from graspdiagram.errors import ModelFileError
from graspdiagram.paths import model_file
from graspdiagram.station.arms import ArmSpec

GRASP_FRAME = "grasp_frame"
CAMERA_FRAME = "camera_optical"


def make_parser(plant: MultibodyPlant) -> Parser:
    """A parser that resolves package://pybullet_data (the Panda meshes) from the install."""
    import pybullet_data

    parser = Parser(plant)
    if not parser.package_map().Contains("pybullet_data"):
        parser.package_map().Add("pybullet_data", pybullet_data.getDataPath())
    return parser


@dataclass(frozen=True)
class ArmInstances:
    arm: ModelInstanceIndex
    gripper: ModelInstanceIndex


def add_arm(
    plant: MultibodyPlant,
    spec: ArmSpec,
    X_WBase: RigidTransform = RigidTransform(),
    pd_gains: bool = True,
    couple_fingers: bool = True,
) -> ArmInstances:
    """Arm welded to the world at X_WBase, gripper welded to its flange, fingers coupled.

    The URDFs' transmissions give each arm joint and finger 1 an actuator at its effort limit.
    pd_gains=True sets implicit PD gains on them (driven through the plant's desired-state
    ports; needs a discrete plant). Finger 2 follows finger 1 through a coupler constraint,
    like the real grippers' linkages.
    """
    parser = make_parser(plant)
    try:
        (arm,) = parser.AddModels(str(model_file(spec.arm_model)))
        (gripper,) = parser.AddModels(str(model_file(spec.gripper_model)))
    except RuntimeError as err:
        raise ModelFileError(
            f"cannot load the {spec.name} model: {err}",
            "regenerate it with models/robots/generate_robots.py; the Panda meshes come from "
            "the pybullet package (pip install pybullet==3.2.7)",
        ) from err
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(spec.base_link, arm), X_WBase)
    gripper_base = plant.get_body(plant.GetBodyIndices(gripper)[0])
    plant.WeldFrames(
        plant.GetFrameByName(spec.flange_frame, arm),
        gripper_base.body_frame(),
        RigidTransform(RollPitchYaw(*spec.flange_rpy), np.zeros(3)),
    )
    if pd_gains:
        arm_motors = _actuators(plant, arm)
        if len(arm_motors) != len(spec.kp):
            raise ModelFileError(
                f"{spec.arm_model} has {len(arm_motors)} actuated joints, expected {len(spec.kp)}",
                "regenerate the model with models/robots/generate_robots.py",
            )
        for actuator, kp, kd in zip(arm_motors, spec.kp, spec.kd):
            actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
        for actuator in _actuators(plant, gripper):
            actuator.set_controller_gains(PdControllerGains(p=spec.finger_kp, d=spec.finger_kd))
    if couple_fingers:
        finger1 = plant.GetJointByName(spec.finger_joints[0], gripper)
        finger2 = plant.GetJointByName(spec.finger_joints[1], gripper)
        plant.AddCouplerConstraint(finger1, finger2, gear_ratio=1.0, offset=0.0)
    return ArmInstances(arm, gripper)


def _actuators(plant: MultibodyPlant, instance: ModelInstanceIndex) -> list:
    """Actuators of one model instance (GetJointActuatorIndices needs a finalized plant)."""
    found = [plant.get_joint_actuator(JointActuatorIndex(i)) for i in range(plant.num_actuators())]
    return [a for a in found if a.model_instance() == instance]


def grasp_frame(plant: MultibodyPlant, instances: ArmInstances):
    return plant.GetFrameByName(GRASP_FRAME, instances.gripper)


def camera_frame(plant: MultibodyPlant, instances: ArmInstances):
    return plant.GetFrameByName(CAMERA_FRAME, instances.gripper)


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
