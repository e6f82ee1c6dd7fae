"""Fake of kortex_api.autogen.messages.BaseCyclic_pb2: RefreshFeedback's Feedback (Kinova's
BaseCyclic.proto): actuator positions in degrees (0-360), velocities in deg/s, torques in N m."""

from kortex_api._protobuf import FLOAT, UINT32, Message, Repeated
from kortex_api.autogen.messages import InterconnectCyclic_pb2


class ActuatorFeedback(Message):
    FIELDS = {"command_id": UINT32, "status_flags": UINT32, "jitter_comm": UINT32, "position": FLOAT,
              "velocity": FLOAT, "torque": FLOAT, "current_motor": FLOAT, "voltage": FLOAT,
              "temperature_motor": FLOAT, "temperature_core": FLOAT, "fault_bank_a": UINT32,
              "fault_bank_b": UINT32, "warning_bank_a": UINT32, "warning_bank_b": UINT32}


class BaseFeedback(Message):
    FIELDS = {"active_state": UINT32, "arm_voltage": FLOAT, "arm_current": FLOAT}


class Feedback(Message):
    FIELDS = {"frame_id": UINT32, "base": BaseFeedback, "actuators": Repeated(ActuatorFeedback),
              "interconnect": InterconnectCyclic_pb2.Feedback}
