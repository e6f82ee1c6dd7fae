"""graspdiagram: one-demonstration grasp learning as one Drake Diagram (simulation or hardware)."""

__version__ = "0.1.0"
