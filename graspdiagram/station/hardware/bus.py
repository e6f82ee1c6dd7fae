"""The LCM bus of a hardware station and the channel names it uses, from the scenario."""

from __future__ import annotations

import copy
from dataclasses import dataclass

from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem

from graspdiagram.scenario import HardwareConfig
from graspdiagram.station.hardware.clock import Clock, utime
from graspdiagram.station.hardware.publish_gaps import PublishGaps

ARM_CHANNELS = {  # arm -> (arm command, arm status, gripper command, gripper status)
    "panda": ("PANDA_COMMAND", "PANDA_STATUS", "PANDA_HAND_COMMAND", "PANDA_HAND_STATUS"),
    "gen3": ("KINOVA_GEN3_COMMAND", "KINOVA_GEN3_STATUS", "ROBOTIQ_2F85_COMMAND", "ROBOTIQ_2F85_STATUS"),
}


@dataclass(frozen=True)
class Channels:
    arm_command: str
    arm_status: str
    gripper_command: str
    gripper_status: str
    camera_prefix: str

    def camera(self, name: str) -> str:
        return self.camera_prefix + name


def channels_for(arm: str, config: HardwareConfig) -> Channels:
    """The scenario's channel names, the arm's defaults where it leaves them empty."""
    defaults = ARM_CHANNELS[arm]
    given = config.channels
    named = (given.arm_command, given.arm_status, given.gripper_command, given.gripper_status)
    return Channels(*(n or d for n, d in zip(named, defaults)), camera_prefix=given.camera_prefix)


def make_lcm(config: HardwareConfig) -> DrakeLcm:
    """The scenario's bus (DrakeLcm's default multicast URL where it names none)."""
    return DrakeLcm(config.lcm_url) if config.lcm_url else DrakeLcm()


def add_subscriber(builder: DiagramBuilder, name: str, channel: str, lcm_type, lcm, cpp: bool = False):
    """An LcmSubscriberSystem; cpp=True holds the C++ message, for Drake's C++ receivers."""
    return builder.AddNamedSystem(name, LcmSubscriberSystem.Make(
        channel=channel, lcm_type=lcm_type, lcm=lcm, use_cpp_serializer=cpp))


def add_publisher(builder: DiagramBuilder, name: str, channel: str, lcm_type, lcm, period: float,
                  cpp: bool = False, offset: float = 0.0):
    """A periodic LcmPublisherSystem; cpp=True publishes a C++ sender's message."""
    return builder.AddNamedSystem(name, LcmPublisherSystem.Make(
        channel=channel, lcm_type=lcm_type, lcm=lcm, publish_period=period, publish_offset=offset,
        use_cpp_serializer=cpp))


class GatedPublisher(LeafSystem):
    """Publishes the (Python) LCM message on its input every `period` while `active` is true.

    LcmPublisherSystem publishes every period whatever it gets; a station that has no status
    yet, or a peer told to fall silent, must publish nothing. With `stamp` (a Clock) each
    message's utime is set when it goes out: a cached output would repeat an old stamp while
    its inputs stand still; `stamp_delay` (s on that clock, 0 unconnected) backdates it (a peer
    rehearsing a late stream). `active` unconnected: always publish. `gaps` measures the wall-
    clock gaps between publishes (a pause while inactive is not one).
    """

    def __init__(self, channel: str, lcm, period: float, model_message, stamp: Clock | None = None):
        super().__init__()
        self._channel, self._lcm, self._stamp = channel, lcm, stamp
        self.gaps = PublishGaps()
        self._message = self.DeclareAbstractInputPort("message", AbstractValue.Make(model_message))
        self._active = self.DeclareAbstractInputPort("active", AbstractValue.Make(True))
        self._delay = self.DeclareVectorInputPort("stamp_delay", 1)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context):
        if self._active.HasValue(context) and not self._active.Eval(context):
            self.gaps.pause()
            return
        message = self._message.Eval(context)
        if self._stamp is not None:  # stamp the moment it goes out (never a cached stamp)
            message = copy.copy(message)
            delay = float(self._delay.Eval(context)[0]) if self._delay.HasValue(context) else 0.0
            message.utime = utime(self._stamp, context) - int(delay * 1e6)
        self._lcm.Publish(self._channel, message.encode())
        self.gaps.published()
