"""Inertia-axis alignment of masked crops (the paper aligns a candidate to the searched object's
inertia axis before matching; it found screws and other elongated parts confused without it).

Every crop, stored or candidate, is turned into one canonical pose: its mask's major inertia
axis horizontal, with the heavier end (where the mask bunches up; its third moment along +u
is then negative) to the right. That settles the 180-degree ambiguity of an axis for shapes
that are not symmetric; symmetric ones look alike either way. A candidate aligned so is
aligned to every stored object at once, and stored objects' features can be computed once.

Angles follow Segment.principal_axis: image-plane radians in [-pi/2, pi/2), from +u toward +v.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class AxisPose:
    angle: float  # principal axis angle (rad), [-pi/2, pi/2)
    centroid: tuple[float, float]  # u, v
    elongation: float  # sqrt(major / minor) second moment, 1 for a disc
    skew: float  # third moment along the axis direction (sign picks the axis direction)


def mask_axis(mask: np.ndarray) -> AxisPose:
    """Principal (inertia) axis of a binary mask (image moments up to third order)."""
    m = np.ascontiguousarray(np.asarray(mask, bool), dtype=np.uint8)
    mo = cv2.moments(m, binaryImage=True)
    n = mo["m00"]
    if n <= 0:
        raise ValueError("empty mask has no inertia axis")
    cu, cv = mo["m10"] / n, mo["m01"] / n
    cov = np.array([[mo["mu20"], mo["mu11"]], [mo["mu11"], mo["mu02"]]]) / n
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    angle = float(np.arctan2(major[1], major[0]))
    angle = (angle + np.pi / 2) % np.pi - np.pi / 2
    c, s = np.cos(angle), np.sin(angle)
    # Third moment of the coordinate along the axis: E[t^3], t = c du + s dv.
    skew = float((c**3 * mo["mu30"] + 3 * c * c * s * mo["mu21"] + 3 * c * s * s * mo["mu12"]
                  + s**3 * mo["mu03"]) / n)
    elong = float(np.sqrt(max(evals[1], 1e-12) / max(evals[0], 1e-12)))
    return AxisPose(angle, (float(cu), float(cv)), elong, skew)


def canonical_rotation(mask: np.ndarray) -> float:
    """The in-plane rotation (rad, from +u toward +v) that brings the mask to canonical pose."""
    pose = mask_axis(mask)
    rot = -pose.angle
    if pose.skew > 0:  # the long thin tail points along +axis: the heavy end is at -axis
        rot += np.pi
    return float((rot + np.pi) % (2 * np.pi) - np.pi)


def rotate_crop(rgb: np.ndarray, mask: np.ndarray, rotation: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotates a masked crop by `rotation` (rad, +u toward +v) about the mask centroid and
    returns the tight crop of the rotated mask (background zero)."""
    mask = np.asarray(mask, bool)
    h, w = mask.shape
    pose = mask_axis(mask)
    side = int(np.ceil(np.hypot(h, w))) + 2
    # cv2's positive angle turns +u toward -v on screen, so negate.
    A = cv2.getRotationMatrix2D(pose.centroid, -np.degrees(rotation), 1.0)
    A[:, 2] += [side / 2 - pose.centroid[0], side / 2 - pose.centroid[1]]
    rgb_r = cv2.warpAffine(np.ascontiguousarray(rgb), A, (side, side), flags=cv2.INTER_LINEAR,
                           borderValue=(0, 0, 0))
    m_r = cv2.warpAffine(mask.astype(np.uint8) * 255, A, (side, side), flags=cv2.INTER_LINEAR) > 127
    vs, us = np.nonzero(m_r)
    if len(us) == 0:
        return rgb, mask
    crop = (slice(vs.min(), vs.max() + 1), slice(us.min(), us.max() + 1))
    m_c = m_r[crop]
    return (rgb_r[crop] * m_c[..., None]).astype(np.uint8), m_c


def align_canonical(rgb: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The crop in canonical pose, and the rotation applied."""
    rot = canonical_rotation(mask)
    a_rgb, a_mask = rotate_crop(rgb, mask, rot)
    return a_rgb, a_mask, rot


def relative_rotation(candidate_mask: np.ndarray, stored_mask: np.ndarray) -> float:
    """Rotation (rad, +u toward +v) that turns the candidate into the stored object's pose:
    canonicalise the candidate, then undo the stored object's canonicalisation."""
    r = canonical_rotation(candidate_mask) - canonical_rotation(stored_mask)
    return float((r + np.pi) % (2 * np.pi) - np.pi)
