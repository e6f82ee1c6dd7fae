"""The segmenter interface and the helpers every segmenter uses to fill a Segment.

A segmenter turns one camera image (RGB, optionally depth + intrinsics) into object candidates.
With `points` (pixel prompts, e.g. the pinch of a hand) it returns only the segment under those
pixels (at most one). `exclude_mask` marks pixels that belong to no object (a hand, say).
"""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np
from scipy.ndimage import find_objects

from graspdiagram.errors import PerceptionError
from graspdiagram.values import CameraIntrinsics, Segment


class Segmenter(Protocol):
    name: str

    def segment(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None = None,
        intrinsics: CameraIntrinsics | None = None,
        points: Sequence[Sequence[float]] | None = None,
        exclude_mask: np.ndarray | None = None,
    ) -> list[Segment]:
        """Segments, largest first; with `points`, the one segment they select (or none)."""
        ...


def check_images(rgb: np.ndarray, depth: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    """RGB as (H, W, 3) uint8 and depth as (H, W) float32 metres (NaN/inf/<=0 = no reading)."""
    rgb = np.asarray(rgb)
    if rgb.ndim == 3 and rgb.shape[2] == 4:
        rgb = rgb[:, :, :3]
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.size == 0:
        raise PerceptionError(
            f"colour image has shape {rgb.shape}, expected (height, width, 3)",
            "pass an RGB image (8-bit, three channels)",
        )
    if rgb.dtype != np.uint8:
        rgb = np.clip(rgb, 0, 255).astype(np.uint8)
    if depth is not None:
        depth = np.asarray(depth, np.float32)
        if depth.ndim == 3 and depth.shape[2] == 1:
            depth = depth[:, :, 0]
        if depth.shape != rgb.shape[:2]:
            raise PerceptionError(
                f"depth image is {depth.shape[1]}x{depth.shape[0]} but the colour image is "
                f"{rgb.shape[1]}x{rgb.shape[0]}",
                "give a depth image registered to the colour image (same size, same camera)",
            )
    return np.ascontiguousarray(rgb), depth


def valid_depth(depth: np.ndarray) -> np.ndarray:
    return np.isfinite(depth) & (depth > 0)


def principal_axis_px(mask: np.ndarray) -> tuple[np.ndarray, float]:
    """Centroid (u, v) and major-axis angle in [-pi/2, pi/2) from the mask's image moments."""
    v, u = np.nonzero(mask)
    cu, cv = u.mean(), v.mean()
    du, dv = u - cu, v - cv
    mu20, mu02, mu11 = (du * du).mean(), (dv * dv).mean(), (du * dv).mean()
    angle = 0.5 * np.arctan2(2.0 * mu11, mu20 - mu02)
    if angle >= np.pi / 2:  # arctan2 gives (-pi, pi]; halved that is (-pi/2, pi/2]
        angle -= np.pi
    return np.array([cu, cv]), float(angle)


def centroid_and_axis_3d(points_C: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Mean point and unit major axis (largest-variance direction) of a point set."""
    if len(points_C) < 3:
        return None, None
    centroid = points_C.mean(axis=0)
    cov = np.cov((points_C - centroid).T)
    _, vecs = np.linalg.eigh(cov)
    return centroid, vecs[:, -1]


def make_segment(
    mask: np.ndarray,
    rgb: np.ndarray,
    depth: np.ndarray | None = None,
    intrinsics: CameraIntrinsics | None = None,
    score: float = 1.0,
    source: str = "",
    bbox: tuple[int, int, int, int] | None = None,
) -> Segment:
    """A Segment with every field filled from a full-image mask (depth fields when given).

    `bbox` (u0, v0, u1, v1), when the caller knows it, must enclose the mask; it saves work.
    """
    mask = np.asarray(mask, bool)
    if bbox is None:
        rows = np.flatnonzero(mask.any(axis=1))
        cols = np.flatnonzero(mask.any(axis=0))
        if len(rows) == 0:
            raise PerceptionError("the segment mask is empty", "segment an image region that holds an object")
        bbox = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
    u0, v0, u1, v1 = bbox
    crop_mask = mask[v0:v1, u0:u1].copy()
    if not crop_mask.any():
        raise PerceptionError("the segment mask is empty", "segment an image region that holds an object")
    crop_rgb = rgb[v0:v1, u0:u1].copy()
    crop_rgb[~crop_mask] = 0
    centroid_px, angle = principal_axis_px(crop_mask)
    centroid_px = centroid_px + np.array([u0, v0], float)
    centroid_C = axis_C = None
    if depth is not None and intrinsics is not None:
        sub = depth[v0:v1, u0:u1]
        good = crop_mask & valid_depth(sub)
        vv, uu = np.nonzero(good)
        pts = intrinsics.backproject(uu + u0, vv + v0, sub[vv, uu])
        centroid_C, axis_C = centroid_and_axis_3d(pts)
    return Segment(
        mask=mask,
        bbox=(u0, v0, u1, v1),
        crop_rgb=crop_rgb,
        crop_mask=crop_mask,
        centroid_px=centroid_px,
        principal_axis=angle,
        centroid_C=centroid_C,
        axis_C=axis_C,
        score=float(score),
        source=source,
    )


def segments_from_labels(
    labels: np.ndarray,
    rgb: np.ndarray,
    depth: np.ndarray | None,
    intrinsics: CameraIntrinsics | None,
    source: str,
) -> list[Segment]:
    """One Segment per label value 1..N of a label image, largest first."""
    out = []
    for k, sl in enumerate(find_objects(labels), start=1):
        if sl is None:
            continue
        bbox = (sl[1].start, sl[0].start, sl[1].stop, sl[0].stop)
        out.append(make_segment(labels == k, rgb, depth, intrinsics, source=source, bbox=bbox))
    out.sort(key=lambda s: -int(s.crop_mask.sum()))
    return out


def parse_points(points: Sequence[Sequence[float]] | None, shape: tuple[int, int]) -> np.ndarray | None:
    """Prompt points as an (N, 2) float array of (u, v), checked to lie inside the image."""
    if points is None:
        return None
    pts = np.asarray(points, float).reshape(-1, 2)
    if len(pts) == 0:
        return None
    h, w = shape
    bad = ~((pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h))
    if bad.all():
        raise PerceptionError(
            f"every prompt point {pts.round(1).tolist()} lies outside the {w}x{h} image",
            "give prompt points as pixel x,y inside the image",
        )
    return pts[~bad]


def select_by_points(
    segments: list[Segment], points: np.ndarray, max_distance_px: float
) -> list[Segment]:
    """The segment the prompt points fall on (or lie nearest to, within max_distance_px).

    Each point votes for the segment under it, or failing that the nearest one within reach;
    the segment with most votes wins (ties: the one nearest the first point). [] if none.
    """
    if not segments:
        return []
    votes = np.zeros(len(segments))
    first_dist = np.full(len(segments), np.inf)
    for k, (u, v) in enumerate(points):
        ui, vi = int(round(u)), int(round(v))
        dists = np.empty(len(segments))
        for i, seg in enumerate(segments):
            if seg.mask[vi, ui]:
                dists[i] = 0.0
                continue
            u0, v0, u1, v1 = seg.bbox
            # Distance to the mask: cheap bounding-box bound first, exact only when near.
            du = max(u0 - u, 0.0, u - (u1 - 1))
            dv = max(v0 - v, 0.0, v - (v1 - 1))
            if np.hypot(du, dv) > max_distance_px:
                dists[i] = np.inf
                continue
            r = int(np.ceil(max_distance_px)) + 1
            a0, a1 = max(vi - r, 0), min(vi + r + 1, seg.mask.shape[0])
            b0, b1 = max(ui - r, 0), min(ui + r + 1, seg.mask.shape[1])
            window = seg.mask[a0:a1, b0:b1]
            if not window.any():
                dists[i] = np.inf
                continue
            vv, uu = np.nonzero(window)
            dists[i] = float(np.min(np.hypot(uu + b0 - u, vv + a0 - v)))
        best = int(np.argmin(dists))
        if np.isfinite(dists[best]) and dists[best] <= max_distance_px:
            votes[best] += 1
        if k == 0:
            first_dist = dists
    if votes.max() == 0:
        return []
    tied = np.flatnonzero(votes == votes.max())
    winner = tied[np.argmin(first_dist[tied])]
    return [segments[int(winner)]]
