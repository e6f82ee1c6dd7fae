"""Registration of a new object from two RGB-D images (seed 000, section III-A).

    image A: the object alone          image B: a person grasping it (same camera, or a known pose)

1. Hand key points in B (MediaPipe, or given: the simulated tracker), lifted to 3D, to world.
2. The pinch (thumb tip, index tip, their midpoint) is projected into A; those pixels prompt
   the segmenter, which cuts the object out of A (the hand does not occlude it there).
3. The hand must touch that segment in 3D: object points lie near the line between the finger
   tips, or that line passes through the object behind its visible surface (a thick object).
4. Object frame O from the segment (grasp_from_hand.object_frame); the hand's landmarks and
   the gripper grasp go into O; the name is encoded.
5. One transaction in the object store. Every check comes before it: a registration that
   fails (no hand, a hand touching nothing, an empty mask) raises PerceptionError and writes
   nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

import cv2
import numpy as np

from graspdiagram.errors import PerceptionError
from graspdiagram.geometry import UP_W, inverse, transform_points
from graspdiagram.language.semantic import SentenceEncoder
from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeHandTracker
from graspdiagram.perception.hands.pinch import pinch_frame
from graspdiagram.perception.segmentation.base import check_images, valid_depth
from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter
from graspdiagram.perception.size_cue import SIZE_KEY, measure_points
from graspdiagram.registration.grasp_from_hand import (
    GraspFromHandConfig,
    grasp_in_object,
    object_frame,
)
from graspdiagram.values import (
    INDEX_TIP,
    THUMB_TIP,
    CameraIntrinsics,
    HandLandmarks,
    LearnedObject,
    Segment,
)


@dataclass
class RegistrationConfig:
    touch_tolerance: float = 0.015  # object points this close to the pinch segment count
    max_behind_surface: float = 0.15  # the pinch may lie this far behind the visible surface
    min_mask_pixels: int = 30
    grasp: GraspFromHandConfig = field(default_factory=GraspFromHandConfig)


@dataclass
class RegistrationResult:
    learned: LearnedObject
    segment: Segment
    hand: HandLandmarks
    X_WO: np.ndarray
    timings: dict[str, float]


def _as_matrix(X) -> np.ndarray | None:
    if X is None:
        return None
    return X.GetAsMatrix4() if hasattr(X, "GetAsMatrix4") else np.asarray(X, float)


def pinch_pixels(points_W: np.ndarray, X_WC: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """The pinch midpoint, thumb tip and index tip as pixels of camera C (midpoint first)."""
    thumb, index = points_W[THUMB_TIP], points_W[INDEX_TIP]
    p_W = np.stack([0.5 * (thumb + index), thumb, index])
    p_C = transform_points(inverse(X_WC), p_W)
    if (p_C[:, 2] <= 0).any():
        raise PerceptionError(
            "the pinch lies behind the camera that took the object image",
            "take both images with the same camera, or give each image's camera pose",
        )
    return intrinsics.project(p_C)


def segment_points_W(segment: Segment, depth: np.ndarray, intrinsics: CameraIntrinsics,
                     X_WC: np.ndarray) -> np.ndarray:
    u0, v0, u1, v1 = segment.bbox
    sub = depth[v0:v1, u0:u1]
    good = segment.crop_mask & valid_depth(sub)
    vv, uu = np.nonzero(good)
    p_C = intrinsics.backproject(uu + u0, vv + v0, sub[vv, uu])
    return transform_points(X_WC, p_C)


def touch_gap(points_W: np.ndarray, landmarks_W: np.ndarray) -> float:
    """How far (m) the object's points stay from the segment between the finger tips.

    0 when some object point lies between the tips (within the pinch), else the distance of
    the nearest point to that segment.
    """
    thumb, index = landmarks_W[THUMB_TIP], landmarks_W[INDEX_TIP]
    axis = index - thumb
    length = float(np.linalg.norm(axis))
    if length < 1e-6:
        return float(np.min(np.linalg.norm(points_W - thumb, axis=1)))
    axis /= length
    t = np.clip((points_W - thumb) @ axis, 0.0, length)
    nearest = thumb + t[:, None] * axis
    return float(np.min(np.linalg.norm(points_W - nearest, axis=1)))


def pinch_inside_object(
    segment: Segment, depth: np.ndarray, intrinsics: CameraIntrinsics, X_WC: np.ndarray,
    landmarks_W: np.ndarray, tolerance: float, max_behind: float,
) -> bool:
    """Whether the pinch runs through the object as the camera sees it.

    The camera sees only the object's front: between the pads of a grasp on a thick object
    there may be no visible point at all. So: some point of the thumb-index segment projects
    onto the object's mask and lies at most `max_behind` behind its visible surface (and at
    most `tolerance` in front of it). A hand hovering over the object or beside it fails.
    """
    thumb, index = landmarks_W[THUMB_TIP], landmarks_W[INDEX_TIP]
    samples_W = thumb + np.linspace(0.1, 0.9, 9)[:, None] * (index - thumb)
    p_C = transform_points(inverse(X_WC), samples_W)
    if (p_C[:, 2] <= 0).any():
        return False
    uv = np.round(intrinsics.project(p_C)).astype(int)
    mask = cv2.dilate(segment.mask.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    h, w = mask.shape
    for (u, v), z in zip(uv, p_C[:, 2]):
        if not (0 <= u < w and 0 <= v < h) or not mask[v, u]:
            continue
        surface = depth[v, u]
        if not np.isfinite(surface) or surface <= 0:
            continue
        if -tolerance <= z - surface <= max_behind:
            return True
    return False


def register_object(
    name: str,
    object_rgb: np.ndarray,
    grasp_rgb: np.ndarray,
    object_depth: np.ndarray,
    grasp_depth: np.ndarray,
    intrinsics: CameraIntrinsics,
    X_WC_object=None,
    X_WC_grasp=None,
    *,
    store=None,
    encoder=None,
    segmenter=None,
    tracker=None,
    hands: Sequence[HandLandmarks] | None = None,
    config: RegistrationConfig | None = None,
    replace: bool = False,
) -> RegistrationResult:
    """Registers `name`; see the module docstring. Returns what was stored (with its id).

    X_WC_*: camera poses (4x4 or RigidTransform) in a world whose +Z is up; None for both
    means the camera did not move and the table plane (fitted from depth) gives "up".
    `hands`: landmarks already found in the grasp image (with points_C), e.g. from the
    simulated tracker; otherwise `tracker` (default MediaPipe) finds them. `store=None` skips
    the write (a dry run).
    """
    cfg = config or RegistrationConfig()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    name = " ".join(str(name).split())
    if not name:
        raise PerceptionError("the object has no name", "give the object a name, e.g. 'screwdriver'")
    if object_depth is None or grasp_depth is None:
        raise PerceptionError(
            "registration needs a depth image for both the object image and the grasp image",
            "pass --depth-object and --depth-grasp (or --depth for a single still scene)",
        )
    object_rgb, object_depth = check_images(object_rgb, object_depth)
    grasp_rgb, grasp_depth = check_images(grasp_rgb, grasp_depth)
    if object_rgb.shape != grasp_rgb.shape:
        raise PerceptionError(
            f"the object image is {object_rgb.shape[1]}x{object_rgb.shape[0]} and the grasp image "
            f"{grasp_rgb.shape[1]}x{grasp_rgb.shape[0]}",
            "take both images with the same camera",
        )
    if (intrinsics.width, intrinsics.height) != (object_rgb.shape[1], object_rgb.shape[0]):
        raise PerceptionError(
            f"the intrinsics are for {intrinsics.width}x{intrinsics.height} images, the images are "
            f"{object_rgb.shape[1]}x{object_rgb.shape[0]}",
            "give the intrinsics of the camera that took the images",
        )
    X_obj, X_grasp = _as_matrix(X_WC_object), _as_matrix(X_WC_grasp)
    if (X_obj is None) != (X_grasp is None):
        raise PerceptionError(
            "a camera pose was given for one image only",
            "give both camera poses, or neither (the camera did not move)",
        )
    if segmenter is None:
        segmenter = TabletopSegmenter()
    up_W = UP_W
    if X_obj is None:
        X_obj = X_grasp = np.eye(4)
        up_W = _table_up_in_camera(segmenter, object_depth, intrinsics)

    # 1. the hand
    if hands is None:
        if tracker is None:
            tracker = MediaPipeHandTracker()
        hands = tracker.detect(grasp_rgb, grasp_depth, intrinsics)
    timings["hands"] = time.perf_counter() - t0
    hands = [h for h in hands if h.points_C is not None]
    if not hands:
        raise PerceptionError(
            "no hand found in the grasp image",
            "take the grasp image with the person's hand on the object, fingers in view, well lit",
        )

    # 2.-3. the object under the pinch, touched by the hand
    t1 = time.perf_counter()
    chosen = None
    failures = []
    for hand in hands:
        landmarks_W = transform_points(X_grasp, hand.points_C)
        prompts = pinch_pixels(landmarks_W, X_obj, intrinsics)
        inside = (
            (prompts[:, 0] >= 0) & (prompts[:, 0] < intrinsics.width)
            & (prompts[:, 1] >= 0) & (prompts[:, 1] < intrinsics.height)
        )
        if not inside.any():
            failures.append("the pinch is outside the object image")
            continue
        segments = segmenter.segment(object_rgb, object_depth, intrinsics, points=prompts[inside])
        if not segments:
            failures.append("no object segment under the pinch")
            continue
        segment = segments[0]
        if int(segment.crop_mask.sum()) < cfg.min_mask_pixels:
            raise PerceptionError(
                f"the object's mask is empty ({int(segment.crop_mask.sum())} pixels)",
                "move the camera closer or give the segmenter a better view of the object",
            )
        points_W = segment_points_W(segment, object_depth, intrinsics, X_obj)
        if len(points_W) < cfg.min_mask_pixels:
            raise PerceptionError(
                "the object's mask has (almost) no depth readings",
                "check that the depth camera sees the object",
            )
        gap = touch_gap(points_W, landmarks_W)
        if gap > cfg.touch_tolerance and not pinch_inside_object(
            segment, object_depth, intrinsics, X_obj, landmarks_W, cfg.touch_tolerance,
            cfg.max_behind_surface,
        ):
            failures.append(f"the hand's pinch is {gap * 100:.1f} cm from the nearest object "
                            "and does not pass through it")
            continue
        chosen = (hand, landmarks_W, segment, points_W)
        break
    timings["segment"] = time.perf_counter() - t1
    if chosen is None:
        raise PerceptionError(
            "the hand touches no object segment (" + "; ".join(failures) + ")",
            "show the grasp with thumb and index finger on the object's two sides, the object "
            "standing where it was in the object image",
        )
    hand, landmarks_W, segment, points_W = chosen

    # 4. object frame, grasp, landmarks in O, name encoding
    X_WO = object_frame(points_W, up_W)
    grasp = grasp_in_object(landmarks_W, X_WO, cfg.grasp)
    landmarks_O = transform_points(inverse(X_WO), landmarks_W)
    X_WG, _ = pinch_frame(landmarks_W, cfg.grasp.min_tip_distance)
    t2 = time.perf_counter()
    if encoder is None:
        encoder = SentenceEncoder()
    embedding = encoder.encode([name])[0]
    timings["encode"] = time.perf_counter() - t2
    learned = LearnedObject(
        name=name,
        name_embedding=embedding,
        image_rgb=segment.crop_rgb,
        mask=segment.crop_mask,
        principal_axis=float(segment.principal_axis),
        method="imitation",
        hand_landmarks_O=landmarks_O,
        grasp=grasp,
        embedding_model=getattr(encoder, "model_id", type(encoder).__name__),
        extra={
            "bbox": [int(v) for v in segment.bbox],
            "centroid_px": [float(v) for v in segment.centroid_px],
            "X_WO": X_WO.tolist(),
            SIZE_KEY: measure_points(points_W, up_W).as_dict(),
            "X_WG": X_WG.tolist(),
            "X_WC_object": X_obj.tolist(),
            "X_WC_grasp": X_grasp.tolist(),
            "intrinsics": [intrinsics.width, intrinsics.height, intrinsics.fx, intrinsics.fy,
                           intrinsics.cx, intrinsics.cy],
            "hand_pixels": hand.pixels.tolist(),
            "handedness": hand.handedness,
            "hand_score": float(hand.score),
            "segmenter": getattr(segmenter, "name", type(segmenter).__name__),
            "tracker": getattr(tracker, "name", "given"),
        },
    )
    # 5. the one write
    t3 = time.perf_counter()
    if store is not None:
        store.add_object(learned, replace=replace)
    timings["store"] = time.perf_counter() - t3
    timings["total"] = time.perf_counter() - t0
    return RegistrationResult(learned, segment, hand, X_WO, timings)


def _table_up_in_camera(segmenter, depth: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """The table normal in the camera frame (pointing toward the camera): "up" without a pose."""
    fit = getattr(segmenter, "table_plane", None)
    if fit is None:
        fit = TabletopSegmenter().table_plane
    normal, _ = fit(depth, intrinsics)
    return normal
