"""Fake of kortex_api.SessionManager: CreateSession(CreateSessionInfo) and CloseSession(options)."""

from kortex_api import _fake


class SessionManager:
    def __init__(self, router):
        self.router = router
        _fake.ARM.record("SessionManager", transport=router.transport.kind)

    def CreateSession(self, create_session_info) -> None:
        _fake.ARM.create_session(self.router, create_session_info)

    def CloseSession(self, options=None) -> None:
        _fake.ARM.close_session(self.router, options)
