"""Each example a newcomer copies from runs, in its short mode."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.slow
@pytest.mark.parametrize("script, args", [("test_one_system.py", []),
                                          ("imitation_in_meshcat.py", ["--short"]),
                                          ("pick_learned_object.py", ["--short"])])
def test_example_runs(script, args):
    result = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                            timeout=900, env={**os.environ})
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
