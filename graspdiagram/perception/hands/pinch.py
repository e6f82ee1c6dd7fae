"""The pinch frame of a hand: where a parallel gripper would be, from 21 3D key points.

Grasp frame G: origin midway between the thumb and index tips, +Y_G along thumb tip -> index
tip (the closing axis), +Z_G the approach: from the palm (mean of the wrist and the index /
middle knuckles) toward the pinch, made orthogonal to +Y_G. The same G as values.ParallelGrasp
and the stations' `ee_pose`.
"""

from __future__ import annotations

import numpy as np

from graspdiagram.errors import PerceptionError
from graspdiagram.geometry import frame_from_axes
from graspdiagram.values import INDEX_MCP, INDEX_TIP, MIDDLE_MCP, NUM_HAND_LANDMARKS, THUMB_TIP, WRIST

PALM_POINTS = (WRIST, INDEX_MCP, MIDDLE_MCP)
MIN_TIP_DISTANCE = 0.002  # metres: tips closer than this give no closing axis


def pinch_frame(points: np.ndarray, min_tip_distance: float = MIN_TIP_DISTANCE) -> tuple[np.ndarray, float]:
    """Grasp frame G (4x4, in the frame the points are in) and the thumb-index tip distance."""
    points = np.asarray(points, float)
    if points.shape != (NUM_HAND_LANDMARKS, 3) or not np.isfinite(points).all():
        raise PerceptionError(
            f"hand key points must be 21 finite 3D points, got shape {points.shape}",
            "lift the landmarks to 3D with a depth image and camera intrinsics first",
        )
    thumb, index = points[THUMB_TIP], points[INDEX_TIP]
    origin = 0.5 * (thumb + index)
    y = index - thumb
    distance = float(np.linalg.norm(y))
    if distance < min_tip_distance:
        raise PerceptionError(
            f"thumb and index tips are {distance * 1000:.1f} mm apart: no closing direction",
            "show a grasp with the thumb and index finger on two sides of the object",
        )
    y /= distance
    palm = points[list(PALM_POINTS)].mean(axis=0)
    approach = origin - palm
    z = approach - (approach @ y) * y
    if np.linalg.norm(z) < 1e-6:
        raise PerceptionError(
            "the palm lies on the line through the thumb and index tips: no approach direction",
            "show a pinch grasp with the palm behind the fingers",
        )
    z /= np.linalg.norm(z)
    return frame_from_axes(np.cross(y, z), y, z, origin), distance
