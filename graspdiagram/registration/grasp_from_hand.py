"""From a hand's key points to a parallel-gripper grasp, expressed in the object's frame.

Grasp frame G (see perception/types.py): origin midway between the thumb and index tips,
+Y_G along thumb tip -> index tip (the closing axis), +Z_G the approach: from the palm (mean
of the wrist and the index / middle knuckles) toward the pinch, made orthogonal to +Y_G.
Width: the tip distance plus a margin (the gripper opens a little wider than the fingers).

Object frame O: origin at the 3D centroid of the object's segment, +Z_O the table normal (up),
+X_O the segment's principal axis projected onto the table plane, signed toward the side the
points' distribution is skewed to (so that it is the same side of the object when it is found
elsewhere). A grasp stored in O transfers to a new pose of the object by X_WG = X_WO X_OG.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspdiagram.errors import PerceptionError
from graspdiagram.perception.types import (
    INDEX_MCP,
    INDEX_TIP,
    MIDDLE_MCP,
    NUM_HAND_LANDMARKS,
    THUMB_TIP,
    WRIST,
    ParallelGrasp,
)

PALM_POINTS = (WRIST, INDEX_MCP, MIDDLE_MCP)


@dataclass
class GraspFromHandConfig:
    width_margin: float = 0.02  # metres added to the tip distance
    min_tip_distance: float = 0.002  # tips closer than this give no closing axis


def _frame(x: np.ndarray, y: np.ndarray, z: np.ndarray, origin: np.ndarray) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, y, z])
    X[:3, 3] = origin
    return X


def inverse(X: np.ndarray) -> np.ndarray:
    Xi = np.eye(4)
    Xi[:3, :3] = X[:3, :3].T
    Xi[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return Xi


def transform_points(X: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.asarray(p, float) @ X[:3, :3].T + X[:3, 3]


def pinch_frame(points: np.ndarray, config: GraspFromHandConfig | None = None) -> tuple[np.ndarray, float]:
    """Grasp frame G (4x4, in the frame the points are in) and the thumb-index tip distance."""
    cfg = config or GraspFromHandConfig()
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
    if distance < cfg.min_tip_distance:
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
    return _frame(np.cross(y, z), y, z, origin), distance


def object_frame(points_W: np.ndarray, up_W: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """X_WO from an object's surface points (see the module docstring)."""
    points_W = np.asarray(points_W, float)
    if len(points_W) < 3:
        raise PerceptionError(
            f"the object's segment has {len(points_W)} points with depth: too few for a frame",
            "check that the depth image sees the object (and is registered to the colour image)",
        )
    up = np.asarray(up_W, float)
    up = up / np.linalg.norm(up)
    centroid = points_W.mean(axis=0)
    rel = points_W - centroid
    flat = rel - np.outer(rel @ up, up)
    # any two directions spanning the table plane
    e1 = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    uv = np.stack([flat @ e1, flat @ e2], axis=1)
    _, vecs = np.linalg.eigh(np.cov(uv.T))
    major = vecs[:, -1]
    x = major[0] * e1 + major[1] * e2
    s = flat @ x
    skew = float(np.mean(s**3))
    if abs(skew) > 1e-12 and skew < 0:
        x = -x
    elif abs(skew) <= 1e-12 and x @ (e1 + 0.5 * e2) < 0:  # symmetric: any fixed choice
        x = -x
    x /= np.linalg.norm(x)
    return _frame(x, np.cross(up, x), up, centroid)


def grasp_in_object(
    landmarks_W: np.ndarray, X_WO: np.ndarray, config: GraspFromHandConfig | None = None
) -> ParallelGrasp:
    """The hand's pinch as a parallel-gripper grasp G expressed in the object frame O."""
    cfg = config or GraspFromHandConfig()
    X_WG, distance = pinch_frame(landmarks_W, cfg)
    X_OG = inverse(X_WO) @ X_WG
    return ParallelGrasp(
        X_FG=X_OG,
        width=distance + cfg.width_margin,
        frame="object",
        extra={"tip_distance": distance, "width_margin": cfg.width_margin},
    )


def transfer_grasp(grasp: ParallelGrasp, X_WO: np.ndarray) -> np.ndarray:
    """X_WG for a grasp stored in O, with the object now at X_WO."""
    if grasp.frame != "object":
        raise PerceptionError(
            f"the grasp is expressed in the {grasp.frame} frame, not the object's",
            "transfer only grasps made by grasp_in_object",
        )
    return np.asarray(X_WO, float) @ np.asarray(grasp.X_FG, float)
