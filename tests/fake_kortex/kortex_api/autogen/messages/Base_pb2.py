"""Fake of kortex_api.autogen.messages.Base_pb2: the messages and enum values (Kinova's Base.proto)
that joint speed, stop, servoing mode and gripper commands take."""

from kortex_api._protobuf import FLOAT, UINT32, Message, Repeated

# ServoingMode
UNSPECIFIED_SERVOING_MODE, SINGLE_LEVEL_SERVOING, LOW_LEVEL_SERVOING, BYPASS_SERVOING = 0, 2, 3, 4
# GripperMode
UNSPECIFIED_GRIPPER_MODE, GRIPPER_FORCE, GRIPPER_SPEED, GRIPPER_POSITION = 0, 1, 2, 3


class ServoingModeInformation(Message):
    FIELDS = {"servoing_mode": UINT32}


class JointSpeed(Message):
    FIELDS = {"joint_identifier": UINT32, "value": FLOAT, "duration": UINT32}


class JointSpeeds(Message):
    FIELDS = {"joint_speeds": Repeated(JointSpeed), "duration": UINT32}


class Finger(Message):
    FIELDS = {"finger_identifier": UINT32, "value": FLOAT}


class Gripper(Message):
    FIELDS = {"finger": Repeated(Finger)}


class GripperCommand(Message):
    FIELDS = {"mode": UINT32, "gripper": Gripper, "duration": UINT32}
