"""Where a run's objects lie, who moves them and who shows the grasp: its world. One protocol
for both methods' runners, benches and demos.

    SimulatedWorld     a SimStation's plant holds the objects (the robot's own simulated
                       station, or hwsim's beside a hardware diagram in one process); with a
                       simulated person it also holds their hand, so teaching works
    HwsimProcessWorld  graspdiagram hwsim in another process: objects are put down and their true
                       poses read over hwsim's world channel (hwsim/world.py), in real time;
                       hwsim has no person's hand, so objects are taught in simulation first
    LabWorld           a real lab: nothing to read or move; the person is real

`root` is the context of the diagram the runner simulates. The robot's diagram never sees a
world: the runners speak for the person and judge on the world's poses.
"""

from __future__ import annotations

from typing import Mapping, Protocol

from pydrake.math import RigidTransform

from graspdiagram.errors import GraspDiagramError
from graspdiagram.hwsim.world import FRAMES_AFTER_MOVE_S, HWSIM_STARTUP_S, RemoteWorld
from graspdiagram.simulated.hand import HandPose, PinchTarget
from graspdiagram.simulated.person import SimulatedPerson
from graspdiagram.values import CameraIntrinsics

Poses = Mapping[str, RigidTransform]


class World(Protocol):
    paced: bool  # runs against the wall clock (the runner paces its simulation to real time)
    frames_s: float  # after objects were put down: how long until frames show them
    startup_s: float  # how long the streams and the world may take to start
    has_truth: bool  # object_pose reads where objects really are (False: a real lab)

    @property
    def objects(self) -> list[str]: ...

    def ready(self) -> bool: ...

    def object_pose(self, root, instance: str) -> RigidTransform: ...

    def put(self, root, poses: Poses) -> None: ...

    def arrived(self, poses: Poses, stacked: tuple[str, ...] = ()) -> bool: ...

    def check_teaching(self, instance: str) -> None: ...

    def pinch(self, root, instance: str, intrinsics: CameraIntrinsics) -> tuple[HandPose, PinchTarget]: ...

    def withdraw_hand(self, root) -> None: ...


class SimulatedWorld:
    """`station` (a SimStation) inside the simulated diagram; `person` (optional) poses the
    hand in that station's plant."""

    paced = False  # simulated as fast as it goes
    frames_s = 0.0  # the wrist camera renders what it is asked for: a moved object is seen at once
    startup_s = 10.0  # simulated s for the streams to start (nothing to wait for here)
    has_truth = True

    def __init__(self, station, person: SimulatedPerson | None = None):
        self.station, self.person = station, person

    def _context(self, root):
        return self.station.GetMyMutableContextFromRoot(root)

    @property
    def objects(self) -> list[str]:
        return list(self.station.objects)

    def ready(self) -> bool:
        return True

    def object_pose(self, root, instance: str) -> RigidTransform:
        return self.station.object_pose(self._context(root), instance)

    def put(self, root, poses: Poses) -> None:
        context = self._context(root)
        for name, X_WO in poses.items():
            self.station.set_object_pose(context, name, X_WO)

    def arrived(self, poses: Poses, stacked: tuple[str, ...] = ()) -> bool:
        return True

    def check_teaching(self, instance: str) -> None:
        if self.person is None:
            raise GraspDiagramError(f"nobody in this simulated world can show the grasp on {instance!r}",
                                    "build the diagram with the simulated person's hand (hand_model_file)")

    def pinch(self, root, instance: str, intrinsics: CameraIntrinsics):
        self.check_teaching(instance)
        return self.person.pinch(self._context(root), instance, intrinsics)

    def withdraw_hand(self, root) -> None:
        if self.person is not None:
            self.person.withdraw_hand(self._context(root))


class HwsimProcessWorld:
    """hwsim in another process, over its world channel (`remote` shares the simulated
    diagram's bus, whose subscriptions are handled as that diagram runs)."""

    paced = True  # hwsim runs against the wall clock
    frames_s = FRAMES_AFTER_MOVE_S
    startup_s = HWSIM_STARTUP_S
    has_truth = True
    tolerance_m = 0.01  # an object put down is where asked once it has settled ...
    stacked_tolerance_m = 0.04  # ... one laid on another settles farther

    def __init__(self, remote: RemoteWorld, objects: list[str]):
        self.remote, self._objects = remote, list(objects)

    @property
    def objects(self) -> list[str]:
        return list(self._objects)

    def ready(self) -> bool:
        return all(name in self.remote.poses for name in self._objects)

    def object_pose(self, root, instance: str) -> RigidTransform:
        return self.remote.object_pose(instance)

    def put(self, root, poses: Poses) -> None:
        self.remote.request(dict(poses))

    def arrived(self, poses: Poses, stacked: tuple[str, ...] = ()) -> bool:
        return all(self.remote.arrived(name, X_WO, self.stacked_tolerance_m if name in stacked else self.tolerance_m)
                   for name, X_WO in poses.items())

    def check_teaching(self, instance: str) -> None:
        raise GraspDiagramError(
            f"cannot teach {instance!r} against graspdiagram hwsim: it simulates the arm, the gripper and "
            "the cameras, not a person's hand showing the grasp",
            "teach the objects in simulation first (the object store carries over, as bench imitation "
            "--hwsim-process does), or on the real arm with a person in front of the camera")

    def pinch(self, root, instance: str, intrinsics: CameraIntrinsics):
        self.check_teaching(instance)

    def withdraw_hand(self, root) -> None:
        """No hand to withdraw."""


class LabWorld:
    """A real table in a lab: the objects are where a person put them and no truth is read
    (picks are reported as the robot saw them); a real person shows the grasps."""

    paced = True
    frames_s = 0.0
    startup_s = 60.0  # the arm's drivers and cameras starting
    has_truth = False

    @property
    def objects(self) -> list[str]:
        return []

    def ready(self) -> bool:
        return True

    def object_pose(self, root, instance: str) -> RigidTransform:
        raise GraspDiagramError(f"no true pose of {instance!r} in a real lab",
                                "judge the pick by eye (the session reports what the robot did)")

    def put(self, root, poses: Poses) -> None:
        raise GraspDiagramError("nobody simulated moves objects in a real lab", "move them yourself")

    def arrived(self, poses: Poses, stacked: tuple[str, ...] = ()) -> bool:
        return True

    def check_teaching(self, instance: str) -> None:
        """A real person teaches: show the grasp to the wrist camera when the robot waits for it."""

    def pinch(self, root, instance: str, intrinsics: CameraIntrinsics):
        """The real person pinches; nothing is simulated."""

    def withdraw_hand(self, root) -> None:
        """The person takes their hand away themselves."""
