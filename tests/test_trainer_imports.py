"""The single-demo Trainer trains on a worker thread; what torch loads lazily on an optimizer's
first step (torch._dynamo and its native libraries) is loaded when the trainer is imported,
on the importing thread, never in the worker beside the running simulator."""

import subprocess
import sys


def test_importing_the_trainer_loads_torch_dynamo_on_the_importing_thread():
    code = ("import sys, graspdiagram.single_demo.trainer; "
            "print('torch._dynamo' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "True"
