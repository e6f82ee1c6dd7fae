"""SegmenterSystem: a Drake LeafSystem around any Segmenter.

Inputs: `color_image` (ImageRgba8U), `depth_image` (ImageDepth32F, optional: leave it
unconnected for RGB-only), `prompt_points` (an (N, 2) array of pixels, optional; also
`exclude_mask` (H, W) bool, optional; `enabled` (bool, optional: while false nothing is
segmented and no segments are held, so a view is never read stale; once true, the first frame
is segmented and held until it goes false again: one segmentation per look). Output: `segments`
(list[Segment]). Segmentation runs in a periodic unrestricted update (and once at
initialization) and its result is held in state; the output only copies it out.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.values import CameraIntrinsics


class SegmenterSystem(LeafSystem):
    def __init__(self, segmenter, intrinsics: CameraIntrinsics | None, period: float = 0.1):
        super().__init__()
        self.segmenter = segmenter
        self.intrinsics = intrinsics
        self._color = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._points = self.DeclareAbstractInputPort("prompt_points", AbstractValue.Make(np.zeros((0, 2))))
        self._exclude = self.DeclareAbstractInputPort(
            "exclude_mask", AbstractValue.Make(np.zeros((0, 0), bool)))
        self._enabled = self.DeclareAbstractInputPort("enabled", AbstractValue.Make(True))
        self._state = self.DeclareAbstractState(AbstractValue.Make([]))
        self._looked = self.DeclareAbstractState(AbstractValue.Make(False))  # segmented since enabled
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
        self.DeclareAbstractOutputPort(
            "segments",
            lambda: AbstractValue.Make([]),
            self._output,
            prerequisites_of_calc={self.abstract_state_ticket(self._state)},
        )

    def _update(self, context, state) -> None:
        gated = self._enabled.HasValue(context)
        if gated and not self._enabled.Eval(context):
            if context.get_abstract_state(self._looked).get_value():
                state.get_mutable_abstract_state(self._state).set_value([])
                state.get_mutable_abstract_state(self._looked).set_value(False)
            return
        if gated and context.get_abstract_state(self._looked).get_value():
            return
        if not self._color.HasValue(context):
            return
        rgb = self._color.Eval(context).data[:, :, :3]
        depth = None
        if self._depth.HasValue(context):
            depth = self._depth.Eval(context).data[:, :, 0]
        points = None
        if self._points.HasValue(context):
            pts = np.asarray(self._points.Eval(context), float).reshape(-1, 2)
            points = pts if len(pts) else None
        exclude = None
        if self._exclude.HasValue(context):
            mask = np.asarray(self._exclude.Eval(context), bool)
            exclude = mask if mask.size else None
        segments = self.segmenter.segment(
            rgb, depth, self.intrinsics if depth is not None else None, points=points,
            exclude_mask=exclude)
        state.get_mutable_abstract_state(self._state).set_value(segments)
        state.get_mutable_abstract_state(self._looked).set_value(gated)

    def _output(self, context, output) -> None:
        output.set_value(list(context.get_abstract_state(self._state).get_value()))
