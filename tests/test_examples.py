"""Each example a newcomer copies from runs, in its short mode, and says what it did."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _run(script: str, *args: str) -> str:
    result = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                            timeout=900, env={**os.environ})
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    return result.stdout


def test_the_one_system_example_prints_the_observe_target_and_the_refused_grasp():
    out = _run("test_one_system.py")
    assert "observe: gripper goes to" in out and "status: observe done: False" in out
    assert re.search(r"grasp without a plan: True False \S", out)  # done, not ok, with a reason


@pytest.mark.slow
def test_the_meshcat_example_learns_the_mug_and_lifts_it():
    out = _run("imitation_in_meshcat.py", "--short")
    assert "learned 'mug'" in out
    assert "holding 'mug'" in out and "| lifted: mug |" in out
    error = float(re.search(r"grip error \(cm\): ([0-9.]+)", out).group(1))
    assert error < 2.0


@pytest.mark.slow
def test_the_store_example_picks_the_box_taught_in_another_diagram():
    out = _run("pick_learned_object.py", "--short")
    assert "taught: learned 'small box'" in out
    assert "-> done holding 'small box'" in out and "judged: lifted and held | lifted: small_box" in out
