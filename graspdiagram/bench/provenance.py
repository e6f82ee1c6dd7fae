"""How to get a bench's result again: the code (git commit, and whether the tree was dirty), the
command line, the full configuration that ran (every dataclass config as a dict, the scenario
as YAML with its hash and file), the main libraries' versions, and the machine (CPU model,
cores, load average at the start and the end). Every bench's JSON carries it under "run"."""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import torch
from pydrake.common.yaml import yaml_dump_typed

from graspdiagram.scenario import Scenario

REPO = Path(__file__).resolve().parents[2]  # the checkout the package was installed from (-e)


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def code_version() -> dict:
    """The commit the code ran at and whether tracked files differed from it (None: not a git
    checkout, e.g. an installed wheel; then the package version alone says what ran)."""
    try:
        package = version("graspdiagram")
    except PackageNotFoundError:
        package = None
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"commit": commit, "dirty": bool(status) if status is not None else None, "package_version": package}


def libraries() -> dict:
    """Versions of the libraries whose numbers a result depends on most (simulation, networks)."""
    out = {}
    for name in ("drake", "torch", "numpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def as_plain(value):
    """A config as JSON-ready values: dataclasses as dicts, enums as their values, paths as text,
    numpy as lists; Drake's config structs (which have no dataclass fields) as their YAML."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: as_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, dict):
        return {str(k): as_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [as_plain(v) for v in value]
    if isinstance(value, (range,)):
        return [value.start, value.stop]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if hasattr(value, "__fields__"):  # a pydrake config struct
        return yaml_dump_typed(value).strip()
    return repr(value)


def scenario_record(scenario: Scenario, file: str | Path | None = None) -> dict:
    text = yaml_dump_typed(scenario)
    return {"file": str(file) if file else None, "sha256": hashlib.sha256(text.encode()).hexdigest(), "yaml": text}


@dataclass
class RunRecord:
    """Started when a bench starts (the load then), finished when it writes its JSON."""

    argv: list[str] = field(default_factory=lambda: list(sys.argv))
    code: dict = field(default_factory=lambda: code_version())  # at the start: the code that was loaded
    started: str = field(default_factory=lambda: time.strftime("%Y-%m-%d %H:%M:%S %Z"))
    load_start: tuple[float, float, float] = field(default_factory=os.getloadavg)
    wall_start: float = field(default_factory=time.perf_counter)

    def finish(self, config: dict | None = None, scenario: Scenario | None = None,
               scenario_file: str | Path | None = None) -> dict:
        return {
            **self.code,
            # the checkout moved on while it ran (a commit, an edit): the code above is the start's
            "code_changed_during_run": code_version() != self.code,
            "command": self.argv,
            "config": as_plain(config or {}),
            "scenario": scenario_record(scenario, scenario_file) if scenario is not None else None,
            "libraries": libraries(),
            "machine": {
                "cpu_model": cpu_model(), "cores": os.cpu_count(), "platform": platform.platform(),
                "python": platform.python_version(), "torch_threads": torch.get_num_threads(),
                "load_average_start": list(self.load_start), "load_average_end": list(os.getloadavg()),
            },
            "started": self.started,
            "wall_seconds": round(time.perf_counter() - self.wall_start, 1),
        }
