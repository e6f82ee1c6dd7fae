"""Hand trackers as Drake LeafSystems, with one output for real and simulated hands.

Output `hand_landmarks`: list[HandLandmarks] (best first; empty when no hand is seen).
- MediaPipeHandTrackerSystem: inputs `color_image` (ImageRgba8U) and `depth_image`
  (ImageDepth32F, optional; with it the landmarks carry 3D points in the camera frame).
- SimHandTrackerSystem: input `body_poses` (the plant's body poses output); the camera pose is
  fixed (X_WC) or read from the optional `camera_pose` input (RigidTransform).
Input `enabled` (bool, optional): while false nothing is tracked and the output is empty (the
imitation supervisor tracks hands only while it waits for a person's grasp; MediaPipe on every
frame would take a core from the rest of the diagram).
Tracking runs in a periodic unrestricted update (and at initialization), held in state.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.perception.hands import hand_model
from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeHandTracker
from graspdiagram.perception.hands.sim_tracker import SimHandTracker, SimTrackerConfig
from graspdiagram.values import CameraIntrinsics


class _HandTrackerSystem(LeafSystem):
    def __init__(self, period: float):
        super().__init__()
        self._state = self.DeclareAbstractState(AbstractValue.Make([]))
        self._enabled = self.DeclareAbstractInputPort("enabled", AbstractValue.Make(True))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
        self.DeclareAbstractOutputPort(
            "hand_landmarks",
            lambda: AbstractValue.Make([]),
            self._output,
            prerequisites_of_calc={self.abstract_state_ticket(self._state)},
        )

    def _track(self, context) -> list | None:
        raise NotImplementedError

    def _update(self, context, state) -> None:
        if self._enabled.HasValue(context) and not self._enabled.Eval(context):
            state.get_mutable_abstract_state(self._state).set_value([])
            return
        hands = self._track(context)
        if hands is not None:
            state.get_mutable_abstract_state(self._state).set_value(hands)

    def _output(self, context, output) -> None:
        output.set_value(list(context.get_abstract_state(self._state).get_value()))


class MediaPipeHandTrackerSystem(_HandTrackerSystem):
    def __init__(self, intrinsics: CameraIntrinsics | None = None, tracker=None, period: float = 0.1):
        if tracker is None:
            tracker = MediaPipeHandTracker()
        self.tracker = tracker
        self.intrinsics = intrinsics
        super().__init__(period)
        self._color = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))

    def _track(self, context):
        if not self._color.HasValue(context):
            return None
        rgb = np.ascontiguousarray(self._color.Eval(context).data[:, :, :3])
        depth = None
        if self._depth.HasValue(context) and self.intrinsics is not None:
            depth = self._depth.Eval(context).data[:, :, 0]
        return self.tracker.detect(rgb, depth, self.intrinsics if depth is not None else None)


class SimHandTrackerSystem(_HandTrackerSystem):
    def __init__(self, plant, hand_instance, intrinsics: CameraIntrinsics, X_WC=None,
                 config: SimTrackerConfig | None = None, period: float = 0.1):
        self.tracker = SimHandTracker(config)
        self.intrinsics = intrinsics
        self.X_WC = None if X_WC is None else (X_WC if isinstance(X_WC, RigidTransform)
                                               else RigidTransform(np.asarray(X_WC)))
        # Each key point is a fixed offset in one body: read the body poses, apply the offsets.
        self._keypoints = []
        for name in hand_model.KEYPOINT_NAMES:
            frame = plant.GetFrameByName(name, hand_instance)
            self._keypoints.append((int(frame.body().index()), frame.GetFixedPoseInBodyFrame()))
        super().__init__(period)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()] * plant.num_bodies()))
        self._camera = self.DeclareAbstractInputPort("camera_pose", AbstractValue.Make(RigidTransform()))

    def _track(self, context):
        if not self._poses.HasValue(context):
            return None
        poses = self._poses.Eval(context)
        X_WC = self._camera.Eval(context) if self._camera.HasValue(context) else self.X_WC
        if X_WC is None:
            return None
        points = np.array([(poses[b] @ X_BF).translation() for b, X_BF in self._keypoints])
        return self.tracker.landmarks_from_points(points, X_WC, self.intrinsics)
