"""Hand trackers as Drake LeafSystems, with one output for real and simulated hands.

Output `hand_landmarks`: list[HandLandmarks] (best first; empty when no hand is seen).
- MediaPipeHandTrackerSystem: inputs `color_image` (ImageRgba8U) and `depth_image`
  (ImageDepth32F, optional; with it the landmarks carry 3D points in the camera frame).
- SimHandTrackerSystem: input `body_poses` (the plant's body poses output); the camera pose is
  fixed (X_WC) or read from the optional `camera_pose` input (RigidTransform).
Input `enabled` (bool, optional): while false nothing is tracked (the imitation supervisor tracks
hands only while it waits for a person's grasp; MediaPipe on every frame would take a core from
the rest of the diagram). Tracking runs on a worker thread (graspdiagram/offload.py); output
`result` (WorkResult) says which frame (its time) the landmarks held come from, so a consumer
takes only hands seen after it started looking.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.offload import OffloadConfig, OffloadedSystem, WorkRequest, frozen
from graspdiagram.perception.hands import hand_model
from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeHandTracker
from graspdiagram.perception.hands.sim_tracker import SimHandTracker, SimTrackerConfig
from graspdiagram.values import CameraIntrinsics


MEDIAPIPE_LATENCY_S = 0.05  # modelled: MediaPipe Hands on a 640x480 frame, 2 cores (bench registration)


class _HandTrackerSystem(OffloadedSystem):
    """Each update while enabled asks for the frame then in view; subclasses say how (`_inputs`,
    on the update) and track it (`_track`, on the worker thread)."""

    def __init__(self, name: str, period: float, offload: OffloadConfig):
        super().__init__(name, period, offload)
        self._enabled = self.DeclareAbstractInputPort("enabled", AbstractValue.Make(True))
        self.DeclareAbstractOutputPort(
            "hand_landmarks",
            lambda: AbstractValue.Make([]),
            lambda context, out: out.set_value(list(self.result(context).value or [])),
            prerequisites_of_calc={self.all_state_ticket()},
        )

    def _inputs(self, context):
        raise NotImplementedError

    def _track(self, inputs) -> list:
        raise NotImplementedError

    def request(self, context, state) -> WorkRequest | None:
        if self._enabled.HasValue(context) and not self._enabled.Eval(context):
            return None
        inputs = self._inputs(context)
        return None if inputs is None else WorkRequest(state.requested + 1, context.get_time(), inputs)

    def work(self, request: WorkRequest) -> list:
        return self._track(request.inputs)


class MediaPipeHandTrackerSystem(_HandTrackerSystem):
    def __init__(self, intrinsics: CameraIntrinsics | None = None, tracker=None, period: float = 0.1,
                 offload: OffloadConfig = OffloadConfig(latency_s=MEDIAPIPE_LATENCY_S)):
        if tracker is None:
            tracker = MediaPipeHandTracker()
        self.tracker = tracker
        self.intrinsics = intrinsics
        super().__init__("mediapipe", period, offload)
        self._color = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))

    def _inputs(self, context):
        if not self._color.HasValue(context):
            return None
        rgb = frozen(np.ascontiguousarray(self._color.Eval(context).data[:, :, :3]))
        depth = None
        if self._depth.HasValue(context) and self.intrinsics is not None:
            depth = frozen(self._depth.Eval(context).data[:, :, 0])
        return rgb, depth

    def _track(self, inputs) -> list:
        rgb, depth = inputs
        return self.tracker.detect(rgb, depth, self.intrinsics if depth is not None else None)


class SimHandTrackerSystem(_HandTrackerSystem):
    def __init__(self, plant, hand_instance, intrinsics: CameraIntrinsics, X_WC=None,
                 config: SimTrackerConfig | None = None, period: float = 0.1,
                 offload: OffloadConfig = OffloadConfig()):
        self.tracker = SimHandTracker(config)
        self.intrinsics = intrinsics
        self.X_WC = None if X_WC is None else (X_WC if isinstance(X_WC, RigidTransform)
                                               else RigidTransform(np.asarray(X_WC)))
        # Each key point is a fixed offset in one body: read the body poses, apply the offsets.
        self._keypoints = []
        for name in hand_model.KEYPOINT_NAMES:
            frame = plant.GetFrameByName(name, hand_instance)
            self._keypoints.append((int(frame.body().index()), frame.GetFixedPoseInBodyFrame()))
        super().__init__("sim_hand", period, offload)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()] * plant.num_bodies()))
        self._camera = self.DeclareAbstractInputPort("camera_pose", AbstractValue.Make(RigidTransform()))

    def _inputs(self, context):
        if not self._poses.HasValue(context):
            return None
        poses = self._poses.Eval(context)
        X_WC = self._camera.Eval(context) if self._camera.HasValue(context) else self.X_WC
        if X_WC is None:
            return None
        return frozen([(poses[b] @ X_BF).translation() for b, X_BF in self._keypoints]), X_WC

    def _track(self, inputs) -> list:
        points, X_WC = inputs
        return self.tracker.landmarks_from_points(points, X_WC, self.intrinsics)
