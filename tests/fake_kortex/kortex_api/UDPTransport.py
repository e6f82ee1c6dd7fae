"""Fake of kortex_api.UDPTransport (cyclic feedback: port 10001)."""

from kortex_api._transport import FakeTransport


class UDPTransport(FakeTransport):
    kind = "UDP"
