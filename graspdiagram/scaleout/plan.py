"""What a sweep runs and where: its jobs, their resources, and the backend."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

LOCAL = "local"  # --ray without an address: start a Ray on this machine
RAY_EXTRA = "pip install 'graspdiagram[ray]'"
KEY_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class ScaleOut:
    """Where a command's jobs run. `ray`: None in-process (Ray never imported), LOCAL for a Ray
    started here with `workers` CPUs (default: the cores), or the address of a running cluster
    (`workers`: at most that many jobs at once; default: the cluster's CPUs). `partial`: the
    folder that keeps finished rows for a resume (None: none kept); `identity`: what the rows
    depend on (the command's options), so that rows of another run are never mixed in."""

    ray: str | None = None
    workers: int | None = None
    partial: Path | None = None
    identity: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Job:
    """One independent piece of work: `fn(shared, *args)`. `key` names it (unique within a map,
    a file name: letters, digits, `_.-`); `size` is its share of the progress bar."""

    key: str
    args: tuple = ()
    size: int = 1

    def __post_init__(self):
        if not KEY_PATTERN.fullmatch(self.key):
            raise ValueError(f"job key {self.key!r} is not a plain file name")


@dataclass(frozen=True)
class Resources:
    """What one job holds while it runs: CPUs (its torch threads, on Ray) and, with `gpu`, one
    GPU where the cluster has any."""

    cpus: float = 1.0
    gpu: bool = False

    @property
    def threads(self) -> int:
        return max(1, int(self.cpus))
