"""Fake of kortex_api.autogen.client_stubs.BaseCyclicClientRpc: RefreshFeedback, answered by the
fake arm with a BaseCyclic_pb2.Feedback."""

from kortex_api import _fake


class BaseCyclicClient:
    def __init__(self, router):
        self.router = router
        _fake.ARM.record("BaseCyclicClient", transport=router.transport.kind)

    def RefreshFeedback(self, deviceId=0, options=None):
        return _fake.ARM.rpc(self.router, "BaseCyclicClient.RefreshFeedback")
