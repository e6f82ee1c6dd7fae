"""The single-demonstration method (seed 001): demonstrate once, train in seconds, servo, grasp.

pipeline.py: record_demonstration, train_for_demonstration, attempt_grasp (each one diagram).
session.py: the `graspdiagram demo --method single-demo` flow with the object store.
teleop.py: a human demonstrates with meshcat sliders and buttons.
"""

from graspdiagram.single_demo.pipeline import (
    AttemptResult,
    SingleDemoConfig,
    attempt_grasp,
    demo_motion,
    hover_pose_over,
    record_demonstration,
    train_for_demonstration,
)

__all__ = [
    "AttemptResult",
    "SingleDemoConfig",
    "attempt_grasp",
    "demo_motion",
    "hover_pose_over",
    "record_demonstration",
    "train_for_demonstration",
]
