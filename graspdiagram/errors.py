"""The one error type users see: what went wrong and how to fix it.

Every failure a user can cause (bad audio, an unknown object, a corrupt store, a missing model
file, a malformed scenario) raises GraspDiagramError with a `fix` hint. The CLI prints both and
exits with status 2; library callers can catch the subclasses.
"""

from __future__ import annotations

import sys
from collections.abc import Callable


class GraspDiagramError(Exception):
    """A user-facing error: `problem` says what is wrong, `fix` says what to do about it."""

    def __init__(self, problem: str, fix: str = ""):
        self.problem = problem
        self.fix = fix
        super().__init__(f"{problem}" + (f"\n  fix: {fix}" if fix else ""))


class ScenarioError(GraspDiagramError):
    """A scenario file or field is malformed, unknown, or points at a missing file."""


class ModelFileError(GraspDiagramError):
    """A model file (robot, object, network weights) is missing or unreadable."""


class AudioError(GraspDiagramError):
    """An audio clip cannot be read or holds no speech."""


class StoreError(GraspDiagramError):
    """The object store is corrupt, foreign, locked, or lacks what was asked for."""


class UnknownObjectError(GraspDiagramError):
    """A spoken object name matches nothing the robot has learned."""


class PerceptionError(GraspDiagramError):
    """Perception found nothing usable: no hand, no segment, an empty mask."""


class DriverError(GraspDiagramError):
    """A hardware driver stopped answering or refused a command."""


def run_command(func: Callable[[], int | None]) -> int:
    """Runs a command-line job: a GraspDiagramError prints `error:` and `fix:` and gives exit
    status 2, an interrupt 130 (the graspdiagram CLI and the stand-alone driver entry point)."""
    try:
        return int(func() or 0)
    except GraspDiagramError as err:
        print(f"error: {err.problem}", file=sys.stderr)
        if err.fix:
            print(f"  fix: {err.fix}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
