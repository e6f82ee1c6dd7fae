"""The robot's own gripper in its wrist camera's view, as a mask for the segmenter.

The wrist camera rides on the gripper, so the fingers are always the nearest thing it sees:
every pixel nearer than the grasp frame G (plus a margin for the fingertips) is the robot, not
an object on the table. Depth alone tells them apart, the same in simulation and on hardware.

Input `depth_image` (ImageDepth32F); output `exclude_mask` ((H, W) bool, True on the robot).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F


def self_depth(X_GC: RigidTransform, margin: float = 0.03) -> float:
    """How near (along the optical axis) the gripper reaches in front of the camera C."""
    return float(X_GC.inverse().translation()[2]) + margin


class SelfMask(LeafSystem):
    def __init__(self, max_depth: float):
        super().__init__()
        self.max_depth = max_depth
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self.DeclareAbstractOutputPort("exclude_mask", lambda: AbstractValue.Make(np.zeros((0, 0), bool)),
                                       self._calc)

    def _calc(self, context, value) -> None:
        depth = self._depth.Eval(context).data[:, :, 0]
        value.set_value(np.isfinite(depth) & (depth > 0) & (depth < self.max_depth))
