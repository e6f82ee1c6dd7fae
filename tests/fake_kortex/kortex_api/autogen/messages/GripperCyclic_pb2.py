"""Fake of kortex_api.autogen.messages.GripperCyclic_pb2: the gripper's cyclic feedback (Kinova's
GripperCyclic.proto): motor position and velocity in percent."""

from kortex_api._protobuf import FLOAT, UINT32, Message, Repeated


class MotorFeedback(Message):
    FIELDS = {"motor_id": UINT32, "position": FLOAT, "velocity": FLOAT, "current_motor": FLOAT, "voltage": FLOAT,
              "temperature_motor": FLOAT}


class Feedback(Message):
    FIELDS = {"status_flags": UINT32, "fault_bank_a": UINT32, "fault_bank_b": UINT32, "warning_bank_a": UINT32,
              "warning_bank_b": UINT32, "motor": Repeated(MotorFeedback)}
