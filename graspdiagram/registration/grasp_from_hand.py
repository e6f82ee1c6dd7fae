"""From a hand's key points to a parallel-gripper grasp, expressed in the object's frame.

Grasp frame G: perception/hands/pinch.py (midway between the thumb and index tips, closing
along +Y_G, approaching along +Z_G). Width: the tip distance plus a margin (the gripper opens a
little wider than the fingers).

Object frame O: origin at the 3D centroid of the object's segment, +Z_O the table normal (up),
+X_O the segment's principal axis projected onto the table plane, signed toward the side the
points' distribution is skewed to (so that it is the same side of the object when it is found
elsewhere). A grasp stored in O transfers to a new pose of the object by X_WG = X_WO X_OG.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspdiagram.errors import PerceptionError
from graspdiagram.geometry import UP_W, frame_from_axes, inverse
from graspdiagram.perception.hands.pinch import MIN_TIP_DISTANCE, pinch_frame
from graspdiagram.values import ParallelGrasp


@dataclass
class GraspFromHandConfig:
    width_margin: float = 0.02  # metres added to the tip distance
    min_tip_distance: float = MIN_TIP_DISTANCE  # tips closer than this give no closing axis


def object_frame(points_W: np.ndarray, up_W: np.ndarray = UP_W) -> np.ndarray:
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
    return frame_from_axes(x, np.cross(up, x), up, centroid)


def grasp_in_object(
    landmarks_W: np.ndarray, X_WO: np.ndarray, config: GraspFromHandConfig | None = None
) -> ParallelGrasp:
    """The hand's pinch as a parallel-gripper grasp G expressed in the object frame O."""
    cfg = config or GraspFromHandConfig()
    X_WG, distance = pinch_frame(landmarks_W, cfg.min_tip_distance)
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
