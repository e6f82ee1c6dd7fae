"""Where an imitation session's objects lie, and who moves them: its table.

    SimulatedTable     the imitation diagram's own simulated station: the simulated person
                       puts objects down and pinches them with the hand model (teaching works)
    HwsimProcessTable  graspdiagram hwsim in another process beside the diagram on the hardware
                       station: objects are put down and their true poses read over hwsim's
                       world channel (hwsim/world.py), in real time; hwsim has no person's
                       hand, so objects are taught in simulation first (the store carries over)
    LabTable           a real lab: nothing to read or move; the person is real (the console)

The session (imitation/session.py) speaks for the person and judges the picks on the table's
poses; the robot's diagram never sees them.
"""

from __future__ import annotations

from pydrake.math import RigidTransform

from graspdiagram.errors import GraspDiagramError
from graspdiagram.hwsim.world import FRAMES_AFTER_MOVE_S, HWSIM_STARTUP_S, RemoteWorld
from graspdiagram.simulated.person import Layout, SimulatedPerson
from graspdiagram.values import CameraIntrinsics


class SimulatedTable:
    """The station's plant holds the objects and the person's hand (a SimStation)."""

    paced = False  # simulated as fast as it goes
    frames_s = 0.0  # the wrist camera renders what it is asked for: a moved object is seen at once
    startup_s = 10.0  # simulated s for the streams to start (nothing to wait for here)

    def __init__(self, station, person: SimulatedPerson):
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

    def put(self, root, layout: Layout) -> None:
        self.person.apply(self._context(root), layout)

    def arrived(self, layout: Layout) -> bool:
        return True

    def check_teaching(self, instance: str) -> None:
        """The person can teach here."""

    def pinch(self, root, instance: str, intrinsics: CameraIntrinsics):
        return self.person.pinch(self._context(root), instance, intrinsics)

    def withdraw_hand(self, root) -> None:
        self.person.withdraw_hand(self._context(root))


class HwsimProcessTable:
    """hwsim in another process, over its world channel (`remote` shares the diagram's bus,
    whose subscriptions are handled as the diagram runs)."""

    paced = True  # hwsim runs against the wall clock
    frames_s = FRAMES_AFTER_MOVE_S
    startup_s = HWSIM_STARTUP_S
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

    def put(self, root, layout: Layout) -> None:
        self.remote.request(layout.poses)

    def arrived(self, layout: Layout) -> bool:
        return all(self.remote.arrived(name, X_WO, self.stacked_tolerance_m if name in layout.stacked
                                       else self.tolerance_m)
                   for name, X_WO in layout.poses.items())

    def check_teaching(self, instance: str) -> None:
        raise GraspDiagramError(
            f"cannot teach {instance!r} against graspdiagram hwsim: it simulates the arm, the gripper and "
            "the cameras, not a person's hand showing the grasp",
            "teach the objects in simulation first (the object store carries over, as bench imitation "
            "--hwsim-process does), or on the real arm with a person in front of the camera")

    def withdraw_hand(self, root) -> None:
        """No hand to withdraw."""


class LabTable:
    """A real table in a lab: the objects are where a person put them and no truth is read
    (picks are reported as the robot saw them); a real person shows the grasps."""

    paced = True
    frames_s = 0.0
    startup_s = 60.0  # the arm's drivers and cameras starting

    @property
    def objects(self) -> list[str]:
        return []

    def ready(self) -> bool:
        return True

    def object_pose(self, root, instance: str) -> RigidTransform:
        raise GraspDiagramError(f"no true pose of {instance!r} in a real lab",
                                "judge the pick by eye (the session reports what the robot did)")

    def put(self, root, layout: Layout) -> None:
        raise GraspDiagramError("nobody simulated moves objects in a real lab", "move them yourself")

    def arrived(self, layout: Layout) -> bool:
        return True

    def check_teaching(self, instance: str) -> None:
        """A real person teaches: show the grasp to the wrist camera when the robot waits for it."""

    def withdraw_hand(self, root) -> None:
        """The person takes their hand away themselves."""
