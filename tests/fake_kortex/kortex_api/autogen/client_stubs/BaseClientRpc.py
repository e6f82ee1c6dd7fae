"""Fake of kortex_api.autogen.client_stubs.BaseClientRpc: the BaseClient calls the Gen3 backend
makes (each recorded, then answered by the fake arm)."""

from kortex_api import _fake


class BaseClient:
    def __init__(self, router):
        self.router = router
        _fake.ARM.record("BaseClient", transport=router.transport.kind)

    def SetServoingMode(self, servomodeinformation, deviceId=0, options=None):
        return _fake.ARM.rpc(self.router, "BaseClient.SetServoingMode", servomodeinformation)

    def SendJointSpeedsCommand(self, jointspeeds, deviceId=0, options=None):
        return _fake.ARM.rpc(self.router, "BaseClient.SendJointSpeedsCommand", jointspeeds)

    def Stop(self, deviceId=0, options=None):
        return _fake.ARM.rpc(self.router, "BaseClient.Stop")

    def SendGripperCommand(self, grippercommand, deviceId=0, options=None):
        return _fake.ARM.rpc(self.router, "BaseClient.SendGripperCommand", grippercommand)
