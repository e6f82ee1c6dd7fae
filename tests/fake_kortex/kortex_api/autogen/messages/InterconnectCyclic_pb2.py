"""Fake of kortex_api.autogen.messages.InterconnectCyclic_pb2: the tool's feedback (Kinova's
InterconnectCyclic.proto; gripper_feedback is one case of its tool_feedback oneof)."""

from kortex_api._protobuf import UINT32, Message
from kortex_api.autogen.messages import GripperCyclic_pb2


class Feedback(Message):
    FIELDS = {"status_flags": UINT32, "gripper_feedback": GripperCyclic_pb2.Feedback}
