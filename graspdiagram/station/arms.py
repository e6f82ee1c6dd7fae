"""The arms the stations know: where their models are and how they are driven.

Both arms present the same grasp frame G (see models/robots/generate_robots.py) and the same
station ports, so everything above the station is arm-agnostic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspdiagram.errors import ScenarioError


@dataclass(frozen=True)
class GripperEnvelope:
    """The gripper's shape in its grasp frame G (+Z_G the approach, +Y_G the closing axis), as
    grasp planning needs it: each finger a box beside its pad, the palm a box above the fingers.
    Read off the gripper models' collision boxes (models/robots/*/)."""

    finger_half_x: float = 0.011  # half a finger's width along +X_G
    finger_thickness: float = 0.012  # a finger's outer face beyond its pad face, along +-Y_G
    tip_z: float = 0.011  # the fingertips this far past G along +Z_G
    palm_half_x: float = 0.02
    palm_half_y: float = 0.065
    palm_z: float = -0.044  # the palm's face toward the fingers, along +Z_G (negative: behind G)


@dataclass(frozen=True)
class ArmSpec:
    name: str
    arm_model: str  # relative to models/
    gripper_model: str  # relative to models/
    base_link: str
    flange_frame: str  # arm frame the gripper base is welded to
    flange_rpy: tuple  # rotation of the gripper base in the flange frame
    finger_joints: tuple[str, str]
    home_q: tuple  # home pose: G at (0.45, 0, 0.30) in W pointing down, +Y_G along +Y_W
    kp: tuple  # joint PD gains (implicit, in the plant's discrete solver)
    kd: tuple
    max_width: float  # gripper opening (m)
    max_force: float  # gripper force (N)
    finger_kp: float
    finger_kd: float
    pad_offset: float  # pad face to finger joint origin (m): width = 2 (q + pad_offset)
    reach: float  # the maker's maximum reach from the base (m)
    gripper: GripperEnvelope
    description: str


PANDA = ArmSpec(
    name="panda",
    arm_model="robots/panda/panda_arm.urdf",
    gripper_model="robots/panda/panda_hand.urdf",
    base_link="panda_link0",
    flange_frame="panda_link8",
    flange_rpy=(0.0, 0.0, -np.pi / 4),  # the Franka Hand sits at -45 deg on the flange
    finger_joints=("panda_hand_finger_joint1", "panda_hand_finger_joint2"),
    home_q=(0.0, -0.2581, 0.0, -2.431, 0.0, 2.1719, 0.7854),
    kp=(800, 800, 800, 800, 300, 200, 100),
    kd=(80, 80, 80, 80, 30, 20, 10),
    max_width=0.08,
    max_force=70.0,
    finger_kp=2000.0,
    finger_kd=600.0,
    pad_offset=0.0015,
    reach=0.855,  # Franka Emika's datasheet
    # panda_hand.urdf: finger boxes 20 mm wide reaching 20.5 mm out from the pad and 8.5 mm past
    # G; the hand's box 63 x 204 mm, its lower face 51 mm behind G
    gripper=GripperEnvelope(finger_half_x=0.01, finger_thickness=0.0205, tip_z=0.0085,
                            palm_half_x=0.0315, palm_half_y=0.102, palm_z=-0.051),
    description="Franka Emika Panda with Franka Hand and a wrist RealSense D435",
)

GEN3 = ArmSpec(
    name="gen3",
    arm_model="robots/gen3/gen3_arm.urdf",
    gripper_model="robots/gen3/gripper_2f85.urdf",
    base_link="base_link",
    flange_frame="end_effector_link",
    flange_rpy=(0.0, 0.0, np.pi / 2),  # fingers close across the vision module's offset
    finger_joints=("robotiq_2f85_finger_joint1", "robotiq_2f85_finger_joint2"),
    home_q=(0.0, 0.3492, 3.1475, -1.4586, 0.0, -1.3328, 1.5755),
    kp=(500, 500, 500, 500, 150, 150, 150),
    kd=(50, 50, 50, 50, 15, 15, 15),
    max_width=0.085,
    max_force=100.0,
    finger_kp=2000.0,
    finger_kd=900.0,
    pad_offset=0.0,
    reach=0.902,  # Kinova's Gen3 user guide (7 DoF)
    # gripper_2f85.urdf: finger boxes 22 x 12 mm reaching 11 mm past G; the palm box 40 x 130 mm,
    # its lower face 44 mm behind G
    gripper=GripperEnvelope(finger_half_x=0.011, finger_thickness=0.012, tip_z=0.011,
                            palm_half_x=0.02, palm_half_y=0.065, palm_z=-0.044),
    description="Kinova Gen3 7-DoF with a Robotiq 2F-85-like gripper and the wrist vision module",
)

ARMS = {spec.name: spec for spec in (PANDA, GEN3)}


def arm_spec(name: str) -> ArmSpec:
    try:
        return ARMS[name]
    except KeyError:
        raise ScenarioError(
            f"unknown arm '{name}' (scenario field 'arm')",
            f"set arm to one of: {', '.join(sorted(ARMS))}",
        ) from None
