"""Fake of kortex_api.RouterClient: RouterClient(transport, error_callback), which carries the
session SessionManager creates on it, and RouterClientSendOptions."""

from kortex_api import _fake


class RouterClientSendOptions:
    def __init__(self):
        self.andForget, self.delay_ms, self.timeout_ms = False, 0, 10000


class RouterClient:
    def __init__(self, transport, errorCallback=None):
        self.transport, self.error_callback, self.session_id = transport, errorCallback, None
        _fake.ARM.record("RouterClient", transport=transport.kind,
                         error_callback=getattr(errorCallback, "__qualname__", repr(errorCallback)))

    @staticmethod
    def basicErrorCallback(exception):
        print(f"router error: {exception}")
