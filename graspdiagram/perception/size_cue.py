"""The size cue: a segment's metric length and width from depth, and how well it agrees with a
stored object's size (what an RGB-D camera gives beyond the paper's 2D image).

Length and width are measured along and across the principal axis of the segment's 3D points
flattened onto the table plane (normal `up_C` in the camera frame; without it, the plane of the
points' two largest spreads). Extents are robust: the spread between the `low` and `high`
percentiles of the projected points, divided by the fraction of a uniform spread those
percentiles cover (so a uniformly sampled box of length L measures about L), never the extremes.

Registration keeps the measurement in LearnedObject.extra["size_m"] = {"length": m, "width": m};
records stored before the cue existed lack the key and `stored_size` gives None for them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from graspdiagram.errors import PerceptionError
from graspdiagram.perception.segmentation.base import valid_depth
from graspdiagram.values import CameraIntrinsics, LearnedObject, Segment

SIZE_KEY = "size_m"  # the LearnedObject.extra key registration stores the size under


@dataclass(frozen=True)
class SizeCueConfig:
    low: float = 2.0  # percentile of the projected points taken as one end
    high: float = 98.0  # ... and the other
    min_points: int = 30  # fewer points with depth: no measurement
    sigma: float = 0.15  # log-ratio spread of `size_similarity` (0.15: 15% off scores 0.61)


@dataclass(frozen=True)
class ObjectSize:
    length: float  # metres along the principal axis
    width: float  # metres across it (in the table plane)

    def as_dict(self) -> dict:
        return asdict(self)


def segment_points_C(segment: Segment, depth: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Camera-frame points (N, 3) of the segment's pixels with a depth reading."""
    u0, v0, u1, v1 = segment.bbox
    sub = np.asarray(depth, float)[v0:v1, u0:u1]
    good = np.asarray(segment.crop_mask, bool) & valid_depth(sub)
    vv, uu = np.nonzero(good)
    return intrinsics.backproject(uu + u0, vv + v0, sub[vv, uu])


def measure_points(points: np.ndarray, up: np.ndarray | None = None,
                   config: SizeCueConfig | None = None) -> ObjectSize:
    """Length and width of a point set (see the module docstring)."""
    cfg = config or SizeCueConfig()
    points = np.asarray(points, float)
    if len(points) < cfg.min_points:
        raise PerceptionError(
            f"the segment has {len(points)} points with depth: too few to measure its size",
            "check that the depth camera sees the object",
        )
    rel = points - points.mean(axis=0)
    if up is not None:
        n = np.asarray(up, float) / np.linalg.norm(up)
        rel = rel - np.outer(rel @ n, n)
        _, vecs = np.linalg.eigh(np.cov(rel.T))
        major = vecs[:, -1]
        minor = np.cross(n, major)
    else:
        _, vecs = np.linalg.eigh(np.cov(rel.T))
        major, minor = vecs[:, -1], vecs[:, -2]
    cover = (cfg.high - cfg.low) / 100.0

    def extent(axis):
        lo, hi = np.percentile(rel @ axis, [cfg.low, cfg.high])
        return float(hi - lo) / cover

    return ObjectSize(extent(major), extent(minor))


def measure_segment(segment: Segment, depth: np.ndarray, intrinsics: CameraIntrinsics,
                    up_C: np.ndarray | None = None, config: SizeCueConfig | None = None) -> ObjectSize:
    """The segment's metric size; `up_C`: the table normal in the camera frame, when known."""
    return measure_points(segment_points_C(segment, depth, intrinsics), up_C, config)


def stored_size(obj: LearnedObject) -> ObjectSize | None:
    """The size kept at registration, or None for a record made before the size cue."""
    entry = (obj.extra or {}).get(SIZE_KEY)
    if not entry:
        return None
    return ObjectSize(float(entry["length"]), float(entry["width"]))


def size_similarity(measured: ObjectSize, stored: ObjectSize, config: SizeCueConfig | None = None) -> float:
    """In (0, 1]: exp(-(log(L/Ls)^2 + log(W/Ws)^2) / (2 sigma^2)); 1 for the same size."""
    cfg = config or SizeCueConfig()
    if min(measured.length, measured.width, stored.length, stored.width) <= 0:
        return 0.0
    d = np.log(measured.length / stored.length) ** 2 + np.log(measured.width / stored.width) ** 2
    return float(np.exp(-d / (2.0 * cfg.sigma**2)))
