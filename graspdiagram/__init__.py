"""graspdiagram: one-demonstration grasp learning as one Drake Diagram (simulation or hardware)."""

import os
import sys

__version__ = "0.1.0"

# torch's optimizers import torch._dynamo, which imports triton; triton's bundled LLVM
# segfaults when loaded into a process that already holds Mesa's LLVM (Drake's VTK renderer).
# Nothing here compiles kernels, so triton is kept out unless explicitly allowed.
if os.environ.get("GRASPDIAGRAM_ALLOW_TRITON") != "1" and "triton" not in sys.modules:
    sys.modules["triton"] = None  # `import triton` now raises ImportError: torch runs without it
