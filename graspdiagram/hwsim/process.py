"""graspdiagram hwsim started as a child process for a rehearsal in two processes (the robot's
diagram here, the simulated arm there, only LCM between them, as with a real arm): the
rehearsal's freshness limits, the child (which stops by itself once the rehearsal has ended, so
none outlives a killed one) and its real-time report.

Both processes run on the wall clock at the scenario's hardware.time_scale. At real time on a
loaded machine one step (a frame rendered, a network forward) can hold a process for 100 ms,
which the 50 ms status limit takes for a stopped driver; slowing both sides (e.g. 0.25) keeps
the real limits, the way to rehearse there. Relaxing the limits instead is an explicit choice,
hardware.rehearsal_age_floor, which hwsim's report (the benches' JSON) records."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from graspdiagram.errors import GraspDiagramError, ScenarioError
from graspdiagram.scenario import Scenario


def rehearsal_scenario(scenario: Scenario) -> Scenario:
    """The scenario of a two-process rehearsal: its freshness limits raised to at least
    hardware.rehearsal_age_floor (0, the default: the real limits, unchanged); every other rule
    (stamps, expiry, modes, holds) stays."""
    hw = scenario.hardware
    floor = hw.rehearsal_age_floor
    if floor < 0:
        raise ScenarioError(f"hardware.rehearsal_age_floor must be 0 or more, not {floor}",
                            "set it to 0 (the real limits) or to the least limit in seconds, e.g. 1.0")
    if floor == 0:
        return scenario
    return dataclasses.replace(scenario, hardware=dataclasses.replace(
        hw, status_age_limit=max(hw.status_age_limit, floor),
        gripper_status_age_limit=max(hw.gripper_status_age_limit, floor),
        camera_age_limit=max(hw.camera_age_limit, floor)))


def _ended(pid: int) -> bool:
    """Whether process `pid` is gone or a zombie (ended, not yet reaped by its parent)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (OSError, IndexError):  # no /proc (not Linux): alive as far as kill tells
        return False


def stop_when_ended(pid: int, poll_s: float = 0.5) -> threading.Thread:
    """Interrupts this process (SIGINT: hwsim stops and writes its report) once process `pid`
    has ended, e.g. a rehearsal killed before it could stop its hwsim child."""
    was_parent = os.getppid() == pid

    def watch():
        while True:
            time.sleep(poll_s)
            if was_parent and os.getppid() != pid:  # reparented: the parent is gone (maybe a zombie)
                break
            if _ended(pid):
                break
        os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=watch, name="parent-watch", daemon=True)
    thread.start()
    return thread


@dataclass
class HwsimChild:
    """A running `graspdiagram hwsim` child; `report` is its real-time report (hwsim's --json:
    realtime_factor, windows_behind, ...) once the block has ended, None if it wrote none."""

    process: subprocess.Popen
    report: dict | None = None


@contextlib.contextmanager
def hwsim_process(scenario: Scenario):
    """Runs `graspdiagram hwsim` on the scenario (its hardware section names the bus) until the
    block ends; raises with hwsim's log where it exits early."""
    with tempfile.TemporaryDirectory(prefix="graspdiagram-hwsim-") as tmp:
        path, log_path, report_path = (Path(tmp) / name for name in ("scenario.yaml", "hwsim.log", "hwsim.json"))
        path.write_text(yaml_dump_typed(scenario))
        with open(log_path, "w") as log:
            process = subprocess.Popen([sys.executable, "-m", "graspdiagram.cli", "hwsim", "--scenario", str(path),
                                        "--json", str(report_path), "--parent-pid", str(os.getpid())],
                                       stdout=log, stderr=subprocess.STDOUT)
        child = HwsimChild(process)
        try:
            time.sleep(0.5)
            if process.poll() is not None:
                raise GraspDiagramError(f"graspdiagram hwsim exited at once: {log_path.read_text()[-800:]}",
                                        "run it alone with the same scenario to see why")
            yield child
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)  # hwsim's clean stop: it writes its report
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
            if report_path.exists():
                child.report = json.loads(report_path.read_text())
