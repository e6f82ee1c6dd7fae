"""graspdiagram hwsim started as a child process for a rehearsal in two processes (the robot's
diagram here, the simulated arm there, only LCM between them, as with a real arm)."""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import Scenario


@contextlib.contextmanager
def hwsim_process(scenario: Scenario, startup_s: float = 60.0):
    """Runs `graspdiagram hwsim` on the scenario (its hardware section names the bus) until the
    block ends; raises with hwsim's log where it exits early."""
    with tempfile.TemporaryDirectory(prefix="graspdiagram-hwsim-") as tmp:
        path, log_path = Path(tmp) / "scenario.yaml", Path(tmp) / "hwsim.log"
        path.write_text(yaml_dump_typed(scenario))
        with open(log_path, "w") as log:
            process = subprocess.Popen([sys.executable, "-m", "graspdiagram.cli", "hwsim", "--scenario", str(path)],
                                       stdout=log, stderr=subprocess.STDOUT)
        try:
            time.sleep(0.5)
            if process.poll() is not None:
                raise GraspDiagramError(f"graspdiagram hwsim exited at once: {log_path.read_text()[-800:]}",
                                        "run it alone with the same scenario to see why")
            yield process
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)  # hwsim's clean stop
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
