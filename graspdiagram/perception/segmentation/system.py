"""SegmenterSystem: a Drake LeafSystem around any Segmenter, its work on a worker thread
(graspdiagram/offload.py).

Inputs: `color_image` (ImageRgba8U), `depth_image` (ImageDepth32F, optional: leave it
unconnected for RGB-only), `camera_pose` (RigidTransform X_WC, optional), `prompt_points` (an
(N, 2) array of pixels, optional), `exclude_mask` ((H, W) bool, optional), `look` (int,
optional: a new look number asks for one segmentation of the frame then in view; -1 or the
same number asks nothing; unconnected, every frame is a new look).

Outputs: `segmented` (SegmentedFrame: the segments with the frame they came from, its look
number, time and camera pose, so a consumer acts on results matched to their frame),
`segments` (its list of Segment), `result` (the WorkResult: status, times).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.offload import OffloadConfig, OffloadedSystem, WorkRequest, frozen
from graspdiagram.values import CameraIntrinsics, Segment

SEGMENT_LATENCY_S = 0.15  # modelled: the tabletop segmenter on a 640x480 frame, 2 cores (bench registration)
NO_LOOK = -1


@dataclass(frozen=True)
class SegmentedFrame:
    """A frame and its segments: what was seen where, when."""

    look: int = NO_LOOK  # the look number it answers (its request's sequence)
    time: float = 0.0  # when the frame was taken (simulated)
    segments: tuple[Segment, ...] = ()
    rgb: np.ndarray | None = None  # (H, W, 3) uint8, frozen
    depth: np.ndarray | None = None  # (H, W) float32 m, frozen
    X_WC: np.ndarray | None = None  # the camera's pose when the frame was taken, frozen 4x4
    exclude: np.ndarray | None = None  # (H, W) bool, frozen: the pixels left out (the robot's own)

    def __deepcopy__(self, memo):
        return self  # immutable: shared, never copied with the state


@dataclass(frozen=True)
class _Frame:
    rgb: np.ndarray
    depth: np.ndarray | None
    X_WC: np.ndarray | None
    points: np.ndarray | None
    exclude: np.ndarray | None


class SegmenterSystem(OffloadedSystem):
    def __init__(self, segmenter, intrinsics: CameraIntrinsics | None, period: float = 0.1,
                 offload: OffloadConfig = OffloadConfig(latency_s=SEGMENT_LATENCY_S)):
        super().__init__("segmenter", period, offload)
        self.segmenter = segmenter
        self.intrinsics = intrinsics
        self._color = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._pose = self.DeclareAbstractInputPort("camera_pose", AbstractValue.Make(RigidTransform()))
        self._points = self.DeclareAbstractInputPort("prompt_points", AbstractValue.Make(np.zeros((0, 2))))
        self._exclude = self.DeclareAbstractInputPort(
            "exclude_mask", AbstractValue.Make(np.zeros((0, 0), bool)))
        self._look = self.DeclareAbstractInputPort("look", AbstractValue.Make(NO_LOOK))
        held = {self.all_state_ticket()}
        self.DeclareAbstractOutputPort("segmented", lambda: AbstractValue.Make(SegmentedFrame()),
                                       lambda c, v: v.set_value(self.segmented(c)), held)
        self.DeclareAbstractOutputPort("segments", lambda: AbstractValue.Make([]),
                                       lambda c, v: v.set_value(list(self.segmented(c).segments)), held)

    def segmented(self, context) -> SegmentedFrame:
        value = self.result(context).value
        return value if value is not None else SegmentedFrame()

    def request(self, context, state) -> WorkRequest | None:
        if not self._color.HasValue(context):
            return None
        if self._look.HasValue(context):
            look = int(self._look.Eval(context))
            if look == NO_LOOK or look == state.requested:
                return None
        else:
            look = state.requested + 1
        depth = frozen(self._depth.Eval(context).data[:, :, 0]) if self._depth.HasValue(context) else None
        X_WC = frozen(self._pose.Eval(context).GetAsMatrix4()) if self._pose.HasValue(context) else None
        points = None
        if self._points.HasValue(context):
            pts = np.asarray(self._points.Eval(context), float).reshape(-1, 2)
            points = frozen(pts) if len(pts) else None
        exclude = None
        if self._exclude.HasValue(context):
            mask = np.asarray(self._exclude.Eval(context), bool)
            exclude = frozen(mask) if mask.size else None
        frame = _Frame(frozen(self._color.Eval(context).data[:, :, :3]), depth, X_WC, points, exclude)
        return WorkRequest(look, context.get_time(), frame)

    def work(self, request: WorkRequest) -> SegmentedFrame:
        frame: _Frame = request.inputs
        segments = self.segmenter.segment(
            frame.rgb, frame.depth, self.intrinsics if frame.depth is not None else None, points=frame.points,
            exclude_mask=frame.exclude)
        return SegmentedFrame(request.sequence, request.time, tuple(segments), frame.rgb, frame.depth, frame.X_WC,
                              frame.exclude)
