"""The simulated tracker: the hand model's 21 key points, seen by a camera, as HandLandmarks.

What MediaPipe would report for the simulated hand, computed from the plant's frame poses:
pixels through the camera's intrinsics, relative z in MediaPipe's units (depth minus the
wrist's, scaled like x: divided by the image width at the wrist's depth), 3D points in the
camera frame, handedness "Right" (the model is a right hand), score 1. Optional Gaussian noise
on pixels and 3D points (seeded) stands in for a real tracker's error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspdiagram.values import WRIST, CameraIntrinsics, HandLandmarks


@dataclass
class SimTrackerConfig:
    pixel_noise: float = 0.0  # standard deviation, pixels
    point_noise: float = 0.0  # standard deviation, metres, on the 3D points
    seed: int = 0
    require_in_view: bool = True  # report nothing when the wrist or the tips leave the image


class SimHandTracker:
    name = "sim"

    def __init__(self, config: SimTrackerConfig | None = None):
        self.config = config or SimTrackerConfig()
        self._rng = np.random.default_rng(self.config.seed)

    def landmarks_from_points(
        self, keypoints_W: np.ndarray, X_WC: np.ndarray, intrinsics: CameraIntrinsics
    ) -> list[HandLandmarks]:
        """The hand's key points (21, 3 in world) as seen by camera C at X_WC."""
        cfg = self.config
        X_WC = X_WC.GetAsMatrix4() if hasattr(X_WC, "GetAsMatrix4") else np.asarray(X_WC, float)
        R, p = X_WC[:3, :3], X_WC[:3, 3]
        points_C = (np.asarray(keypoints_W, float) - p) @ R  # R^T (p_W - p_WC), row-wise
        if cfg.point_noise > 0:
            points_C = points_C + self._rng.normal(0.0, cfg.point_noise, points_C.shape)
        if (points_C[:, 2] <= 0).any():
            return []
        pixels = intrinsics.project(points_C)
        if cfg.pixel_noise > 0:
            # a tracker's error in the image: the 3D points are where the noisy pixels look, at
            # the points' depths (as a tracker's pixels read against a depth image would be)
            pixels = pixels + self._rng.normal(0.0, cfg.pixel_noise, pixels.shape)
            points_C = intrinsics.backproject(pixels[:, 0], pixels[:, 1], points_C[:, 2])
        if cfg.require_in_view:
            inside = (
                (pixels[:, 0] >= 0) & (pixels[:, 0] < intrinsics.width)
                & (pixels[:, 1] >= 0) & (pixels[:, 1] < intrinsics.height)
            )
            if not inside.all():
                return []
        z_wrist = points_C[WRIST, 2]
        relative_z = (points_C[:, 2] - z_wrist) * intrinsics.fx / (z_wrist * intrinsics.width)
        return [
            HandLandmarks(
                pixels=pixels,
                relative_z=relative_z,
                handedness="Right",
                score=1.0,
                points_C=points_C,
            )
        ]
