"""Fake of kortex_api.TCPTransport (Base services: port 10000)."""

from kortex_api._transport import FakeTransport


class TCPTransport(FakeTransport):
    kind = "TCP"
