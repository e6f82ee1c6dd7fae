"""Clearance of a top-down grasp in clutter: will the gripper's fingers or palm strike something
other than the target on the way down, and which nearby grasp of the same object would not?

A transferred grasp (grasp_transfer.py) goes where the person pinched, but a neighbour may now
stand where a finger or the palm comes down. The depth image shows the tops of everything on
the table; a point other than the target's that lies in a finger's or the palm's footprint and
higher than that part's lowest face is in its way (the gripper descends along its approach, so
everything above the part's lowest face within its footprint is swept). The palm is much wider
than the fingers across the closing axis (130 mm on the 2F-85), so a tall neighbour beside a flat
object is struck by the palm even when the fingers pass.

The candidates are the grasp turned about the vertical through G by a few angles and slid along
+X_G (the fingers' width direction, where a long object can be held anywhere along itself) by a
few centimetres, each kept only where the target still lies between the fingers (enough target
points in the fingers' band) about as wide across as at the taught grasp (not much wider, and
not a thin edge or part of it), and not much farther from the object's middle than taught (held
far off its middle, an object swings down about the pads as it rises). The one with
the fewest struck points wins; among equals the one closest to the taught grasp.
"""

from __future__ import annotations

from dataclasses import dataclass

from typing import Callable

import cv2
import numpy as np

from graspdiagram.geometry import transform_points
from graspdiagram.perception.segmentation.base import valid_depth
from graspdiagram.station.arms import GripperEnvelope
from graspdiagram.values import CameraIntrinsics, Segment


@dataclass(frozen=True)
class ClearanceConfig:
    yaws_deg: tuple[float, ...] = (0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0)
    slides: tuple[float, ...] = (0.0, 0.01, -0.01, 0.02, -0.02, 0.03, -0.03, 0.04, -0.04, 0.05, -0.05)  # m along +X_G
    margin: float = 0.004  # m added around every part's footprint
    obstacle_min_height: float = 0.004  # m above the table: lower points are the table
    obstacle_max_height: float = 0.30  # m above the table: higher points are not on the table
    target_dilation_px: int = 4  # the target's mask grown by this (its edge pixels are its own)
    free_points: int = 5  # this many struck points or fewer count as clear (depth noise)
    # A candidate must find the object about as wide across as the taught grasp does: at most
    # this much wider (m), and at least this share of it (not a wheel or an edge of the object)
    max_extra_width: float = 0.01
    min_width_share: float = 0.6
    # A grasp far from the object's middle lets it swing down about the fingers' pads as it rises:
    # a slide may take G at most this much (m) farther from the middle (along +X_G) than taught
    max_slide_away: float = 0.01
    stride: int = 2  # every stride-th pixel of the depth image
    # deviation cost: one unit per this much turn or slide (a turn about G keeps the grasp point
    # where the person pinched; a slide moves it)
    yaw_unit_deg: float = 15.0
    slide_unit: float = 0.005


@dataclass(frozen=True)
class Clearance:
    X_WG: np.ndarray  # the grasp chosen
    struck: int  # points other than the target's in the gripper's way there
    struck_taught: int  # the same at the taught grasp
    yaw_deg: float  # the chosen grasp's turn from the taught one about the vertical
    slide: float  # and its slide along +X_G (m)
    width_across: float  # the target's width across the closing axis there (m)


def target_mask(segment: Segment, shape: tuple[int, int], dilation_px: int) -> np.ndarray:
    """The segment's pixels in the whole image, grown by `dilation_px`."""
    mask = np.zeros(shape, np.uint8)
    u0, v0, u1, v1 = segment.bbox
    mask[v0:v1, u0:u1] = np.asarray(segment.crop_mask, np.uint8)
    if dilation_px > 0:
        mask = cv2.dilate(mask, np.ones((2 * dilation_px + 1, 2 * dilation_px + 1), np.uint8))
    return mask.astype(bool)


def width_across(target_W: np.ndarray, X_WG: np.ndarray, band: float) -> float:
    """How wide the target is along the closing axis +Y_G where the fingers go: its points within
    `band` of G along +X_G (2nd-98th percentile; 0 without enough points there)."""
    offsets = (target_W - X_WG[:3, 3]) @ X_WG[:3, :2]  # along +X_G, +Y_G
    near = offsets[np.abs(offsets[:, 0]) < band, 1]
    if len(near) < 20:
        return 0.0
    lo, hi = np.percentile(near, [2, 98])
    return float(hi - lo)


def obstacle_points_W(depth: np.ndarray, intrinsics: CameraIntrinsics, X_WC: np.ndarray, exclude: np.ndarray,
                      table_z: float, config: ClearanceConfig) -> np.ndarray:
    """Points (N, 3) in W of everything the camera sees on the table but the excluded pixels (the
    target's, the robot's own)."""
    s = config.stride
    d = np.asarray(depth, float)[::s, ::s]
    keep = valid_depth(d) & ~exclude[::s, ::s]
    vv, uu = np.nonzero(keep)
    points = transform_points(X_WC, intrinsics.backproject(uu * s, vv * s, d[vv, uu]))
    height = points[:, 2] - table_z
    return points[(height > config.obstacle_min_height) & (height < config.obstacle_max_height)]


def struck_points(points_W: np.ndarray, X_WG: np.ndarray, width: float, gripper: GripperEnvelope,
                  margin: float) -> int:
    """How many points lie in the way of the gripper, open at `width`, coming down onto X_WG: in a
    finger's or the palm's footprint and nearer the gripper than that part's lowest face, or
    between the fingers (where they close)."""
    p = (points_W - X_WG[:3, 3]) @ X_WG[:3, :3]  # in G
    x, y, z = np.abs(p[:, 0]), np.abs(p[:, 1]), p[:, 2]
    fingers = (x < gripper.finger_half_x + margin) & (y < 0.5 * width + gripper.finger_thickness + margin) \
        & (z < gripper.tip_z + margin)
    palm = (x < gripper.palm_half_x + margin) & (y < gripper.palm_half_y + margin) & (z < gripper.palm_z + margin)
    return int(np.count_nonzero(fingers | palm))


def _turned(X_WG: np.ndarray, yaw_deg: float, slide: float) -> np.ndarray:
    """G slid along its +X_G by `slide`, then turned by `yaw_deg` about the vertical through G."""
    X = X_WG.copy()
    X[:3, 3] = X_WG[:3, 3] + slide * X_WG[:3, 0]
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    X[:3, :3] = Rz @ X_WG[:3, :3]
    return X


def clearest_grasp(X_WG: np.ndarray, target_W: np.ndarray, obstacles_W: np.ndarray,
                   opening: Callable[[float], float], gripper: GripperEnvelope, band: float,
                   config: ClearanceConfig | None = None) -> Clearance:
    """The candidate around X_WG (see the module docstring) with the fewest struck points.
    target_W: the target's points; opening(across): how wide the fingers open for an object
    `across` wide; band: how far along +X_G the fingers reach (width_across)."""
    cfg = config or ClearanceConfig()
    across0 = width_across(target_W, X_WG, band)
    middle = target_W.mean(axis=0) if len(target_W) else X_WG[:3, 3]
    off_middle0 = abs((X_WG[:3, 3] - middle) @ X_WG[:3, 0])
    taught = struck_points(obstacles_W, X_WG, opening(across0), gripper, cfg.margin)
    best = Clearance(X_WG, taught, taught, 0.0, 0.0, across0)
    best_key = (max(taught - cfg.free_points, 0), 0.0)
    if taught <= cfg.free_points:
        return best
    for yaw in cfg.yaws_deg:
        for slide in cfg.slides:
            if yaw == 0.0 and slide == 0.0:
                continue
            X = _turned(X_WG, yaw, slide)
            if abs((X[:3, 3] - middle) @ X_WG[:3, 0]) > off_middle0 + cfg.max_slide_away:
                continue
            across = width_across(target_W, X, band)
            if across <= 0.0 or (across0 > 0.0 and not cfg.min_width_share * across0 <= across
                                 <= across0 + cfg.max_extra_width):
                continue
            n = struck_points(obstacles_W, X, opening(across), gripper, cfg.margin)
            key = (max(n - cfg.free_points, 0), abs(yaw) / cfg.yaw_unit_deg + abs(slide) / cfg.slide_unit)
            if key < best_key:
                best, best_key = Clearance(X, n, taught, yaw, slide, across), key
    return best
