"""hwsim's world channel: where the simulated objects are, and moving them, from another process.

A rehearsal against hwsim in another process needs what a lab gets from a person and their own
eyes: someone to put the object down between attempts, and the truth about whether it rose. The
robot's side never sees this channel (a real arm has none); only the rehearsal's world does.

    hwsim ──HWSIM_WORLD_STATE──► RemoteWorld   the objects' true poses, 20 Hz
    hwsim ◄──HWSIM_WORLD_SET──── RemoteWorld   put these objects at these poses (at rest)

Both carry Drake's lcmt_viewer_draw: one link per object instance (its name, position,
quaternion w x y z). hwsim applies a set request between its paced steps (WorldServer).
"""

from __future__ import annotations

import time

import numpy as np
from drake import lcmt_viewer_draw
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from graspdiagram.errors import GraspDiagramError
from graspdiagram.station import ports

WORLD_STATE_CHANNEL = "HWSIM_WORLD_STATE"
WORLD_SET_CHANNEL = "HWSIM_WORLD_SET"
WORLD_STATE_PERIOD_S = 0.05
# A rehearsal's world over this channel: after hwsim reports objects moved, the frames showing
# them take a camera period, the render and the bus to arrive (0.5 s was too little for the
# first single-demo attempt after training on 2 loaded cores, seen in the demo) ...
FRAMES_AFTER_MOVE_S = 2.0
# ... and hwsim starting beside the diagram (its renderer's first frames) takes a while.
HWSIM_STARTUP_S = 60.0


def encode_poses(poses: dict[str, RigidTransform], utime: int = 0) -> lcmt_viewer_draw:
    message = lcmt_viewer_draw()
    message.timestamp = int(utime)
    message.num_links = len(poses)
    message.link_name = list(poses)
    message.robot_num = [0] * len(poses)
    message.position = [X.translation().tolist() for X in poses.values()]
    message.quaternion = [X.rotation().ToQuaternion().wxyz().tolist() for X in poses.values()]
    return message


def decode_poses(message: lcmt_viewer_draw) -> dict[str, RigidTransform]:
    return {name: RigidTransform(Quaternion(np.asarray(q, float) / np.linalg.norm(q)), np.asarray(p, float))
            for name, p, q in zip(message.link_name, message.position, message.quaternion)}


class WorldStateSender(LeafSystem):
    """hwsim's side: the plant's `body_poses` in, the objects' poses as lcmt_viewer_draw out
    (for an LcmPublisherSystem on WORLD_STATE_CHANNEL). `bodies`: instance name -> body index."""

    def __init__(self, bodies: dict[str, int]):
        super().__init__()
        self.bodies = dict(bodies)
        self._poses = self.DeclareAbstractInputPort(ports.BODY_POSES, AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("world_state", lambda: AbstractValue.Make(lcmt_viewer_draw()), self._calc)

    def _calc(self, context, value) -> None:
        poses = self._poses.Eval(context)
        message = encode_poses({name: poses[i] for name, i in self.bodies.items()}, int(1e6 * context.get_time()))
        value.set_value(message)


class WorldServer:
    """hwsim's side: takes set requests from WORLD_SET_CHANNEL (handled with the bus's other
    subscriptions) and applies them to the simulated station between steps (`apply`)."""

    def __init__(self, lcm, station):
        self.station = station
        self._pending: dict[str, RigidTransform] = {}
        lcm.Subscribe(WORLD_SET_CHANNEL, self._take)

    def _take(self, data: bytes) -> None:
        self._pending.update(decode_poses(lcmt_viewer_draw.decode(data)))

    def apply(self, root_context) -> list[str]:
        """Puts the requested objects where asked (unknown names are skipped); returns those moved."""
        moved = []
        station_context = self.station.GetMyMutableContextFromRoot(root_context)
        for name, X_WO in self._pending.items():
            if name in self.station.objects:
                self.station.set_object_pose(station_context, name, X_WO)
                moved.append(name)
        self._pending.clear()
        return moved


class RemoteWorld:
    """The rehearsal's side: the objects' true poses as hwsim last sent them, and moving them.
    Its bus is the hardware diagram's (its subscriptions are handled as that diagram runs)."""

    def __init__(self, lcm):
        self.lcm = lcm
        self.poses: dict[str, RigidTransform] = {}
        self.received = 0
        lcm.Subscribe(WORLD_STATE_CHANNEL, self._take)

    def _take(self, data: bytes) -> None:
        self.poses = decode_poses(lcmt_viewer_draw.decode(data))
        self.received += 1

    def object_pose(self, instance: str) -> RigidTransform:
        if instance not in self.poses:
            raise GraspDiagramError(
                f"hwsim has not reported object {instance!r} on {WORLD_STATE_CHANNEL} "
                f"(it reports: {', '.join(sorted(self.poses)) or 'nothing yet'})",
                "start graspdiagram hwsim with a scenario that has this object, on the same LCM bus")
        return self.poses[instance]

    def request(self, poses: dict[str, RigidTransform]) -> None:
        """Asks hwsim to put each named object at its pose (all in one step)."""
        self.lcm.Publish(WORLD_SET_CHANNEL, encode_poses(poses, int(1e6 * time.time())).encode())

    def arrived(self, instance: str, X_WO: RigidTransform, tolerance: float = 0.01) -> bool:
        """Whether hwsim reports the object near X_WO (it settles a little once put down)."""
        X = self.poses.get(instance)
        return X is not None and float(np.linalg.norm(X.translation() - X_WO.translation())) < tolerance
