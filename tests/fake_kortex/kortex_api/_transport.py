"""The fake transports' shared behaviour (this fake's own): connect / disconnect, recorded."""

from kortex_api import _fake


class FakeTransport:
    kind = ""

    def __init__(self):
        self.connected, self.ip, self.port = False, None, None
        _fake.ARM.record(f"{self.kind}Transport", id=id(self))

    def connect(self, ip: str, port: int) -> None:
        _fake.ARM.record(f"{self.kind}Transport.connect", ip=ip, port=port)
        if port != _fake.PORTS[self.kind]:
            raise OSError(f"nothing answers {self.kind} on {ip}:{port} (the arm's {self.kind} port is "
                          f"{_fake.PORTS[self.kind]})")
        self.connected, self.ip, self.port = True, ip, port

    def disconnect(self) -> None:
        _fake.ARM.record(f"{self.kind}Transport.disconnect", ip=self.ip, port=self.port)
        self.connected = False
