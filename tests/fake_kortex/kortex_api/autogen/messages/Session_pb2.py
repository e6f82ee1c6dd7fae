"""Fake of kortex_api.autogen.messages.Session_pb2: CreateSessionInfo (Kinova's Session.proto)."""

from kortex_api._protobuf import STRING, UINT32, Message


class CreateSessionInfo(Message):
    FIELDS = {"username": STRING, "password": STRING, "session_inactivity_timeout": UINT32,
              "connection_inactivity_timeout": UINT32}
