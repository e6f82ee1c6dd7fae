"""What the task supervisor exchanges with the systems around it: the motion system's commands
and status, the requests it takes in, the outcomes it reports, and the Registrar it calls.

Plain frozen dataclasses and enums, so that a motion system or a benchmark can name them
without importing the supervisor. The ones carrying images are shared, not copied, when the
diagram's state is (their __deepcopy__ returns them: they are never mutated).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from graspdiagram.imitation.grasp_transfer import GraspPlan, GraspTransferConfig, plan_grasp
from graspdiagram.values import CameraIntrinsics, HandLandmarks, LearnedObject, Segment


class Motion(enum.Enum):
    HOLD = "hold"  # stay where you are, gripper as it is
    OBSERVE = "observe"  # the observe pose (the wrist camera over the workspace)
    SCAN = "scan"  # scan pose `scan_index` (1..N)
    GRASP = "grasp"  # approach, grasp, lift, hold the plan's grasp
    RELEASE = "release"  # lower what is held back onto the table, open, rise


@dataclass(frozen=True)
class MotionCommand:
    kind: Motion = Motion.HOLD
    sequence: int = 0  # a new command has a new sequence
    scan_index: int = 0
    plan: GraspPlan | None = None


@dataclass(frozen=True)
class MotionStatus:
    """What the motion system reports about the command with `sequence`."""

    sequence: int = -1
    done: bool = False  # the pose is reached / the object is held (or it gave up: ok False)
    ok: bool = True
    phase: str = ""  # e.g. "approach", "grasp", "lift", "hold"
    reason: str = ""  # why not, when ok is False


@dataclass(frozen=True)
class Request:
    intent: str  # "learn" or "pick"
    name: str  # the object (for a pick: the stored name the interpreter matched)
    text: str  # what was heard
    sequence: int  # the utterance's sequence
    heard_at: float  # simulation time it arrived


@dataclass(frozen=True)
class StepTiming:
    step: str
    start: float  # simulation time
    end: float
    detail: str = ""
    compute_s: float = 0.0  # wall-clock seconds the step's own computation took (registration, planning)

    @property
    def seconds(self) -> float:
        return self.end - self.start


class Result(enum.Enum):
    NONE = "none"  # nothing finished yet
    DONE = "done"
    REFUSED = "refused"  # nothing stored, nothing moved
    FAILED = "failed"  # tried, did not work (the motion system's reason)
    NOT_FOUND = "not found"
    # said again while the same request was being carried out or waiting: done once, this one
    # dropped (a person repeating themselves is not asking twice)
    REPEATED = "repeated"


@dataclass(frozen=True)
class Outcome:
    result: Result = Result.NONE
    message: str = ""
    request: Request | None = None
    steps: tuple[StepTiming, ...] = ()
    number: int = 0  # counts outcomes: a new one has a higher number
    learned: LearnedObject | None = None
    plan: GraspPlan | None = None
    looked_at: tuple[str, ...] = ()  # the views a pick searched


@dataclass(frozen=True)
class Snapshot:
    """One camera view: what registration and grasp transfer need of it (frozen arrays:
    referenced from the supervisor's state, never copied with it)."""

    rgb: np.ndarray
    depth: np.ndarray
    X_WC: np.ndarray

    def __deepcopy__(self, memo):
        return self


@dataclass(frozen=True)
class RegistrationRequest:
    name: str
    object_view: Snapshot
    grasp_view: Snapshot
    intrinsics: CameraIntrinsics
    hands: tuple[HandLandmarks, ...]

    def __deepcopy__(self, memo):
        return self


@dataclass(frozen=True)
class PlanRequest:
    """What grasp transfer needs to plan a grasp of a found object (grasp_transfer.plan_grasp):
    the stored object, the matched segment and the frame it came from."""

    obj: LearnedObject
    segment: Segment
    depth: np.ndarray
    intrinsics: CameraIntrinsics
    X_WC: np.ndarray
    rotation: float
    config: GraspTransferConfig
    robot_mask: np.ndarray | None

    def __deepcopy__(self, memo):
        return self


def plan_requested(request: PlanRequest) -> GraspPlan:
    """The grasp planner's work (the diagram's GraspPlanner runs it on a worker thread)."""
    return plan_grasp(request.obj, request.segment, request.depth, request.intrinsics, request.X_WC,
                      request.rotation, request.config, robot_mask=request.robot_mask)


# Registers and stores one object in one transaction, or raises GraspDiagramError (and stores
# nothing). Production: imitation/registrar.py's store_registrar (registration/register.py).
Registrar = Callable[[RegistrationRequest], LearnedObject]
