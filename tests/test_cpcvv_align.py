"""Inertia-axis alignment recovers known rotations of synthetic elongated shapes."""

import numpy as np
import pytest

from graspdiagram.learning.cpcvv.align import (canonical_rotation, mask_axis, relative_rotation,
                                               rotate_crop)


def _hammer(angle: float, size: int = 161) -> tuple[np.ndarray, np.ndarray]:
    """A 'hammer': a long handle with a heavy head at one end, rotated by `angle`
    (rad, +u toward +v) about the image centre; colours mark the two ends."""
    v, u = np.mgrid[0:size, 0:size].astype(float)
    c = (size - 1) / 2
    du, dv = u - c, v - c
    # Coordinates in the shape's own frame (x along the handle).
    x = np.cos(angle) * du + np.sin(angle) * dv
    y = -np.sin(angle) * du + np.cos(angle) * dv
    handle = (np.abs(x) <= 60) & (np.abs(y) <= 5)
    head = (x >= 40) & (x <= 60) & (np.abs(y) <= 22)
    mask = handle | head
    rgb = np.zeros((size, size, 3), np.uint8)
    rgb[mask & (x > 0)] = (200, 40, 40)
    rgb[mask & (x <= 0)] = (40, 40, 200)
    return rgb, mask


def _angdiff(a, b, period=2 * np.pi):
    return abs((a - b + period / 2) % period - period / 2)


@pytest.mark.parametrize("angle_deg", [0, 17, 45, 90, 133, -60, 180, -150])
def test_axis_angle_matches_segment_convention(angle_deg):
    a = np.radians(angle_deg)
    _, mask = _hammer(a)
    pose = mask_axis(mask)
    assert -np.pi / 2 <= pose.angle < np.pi / 2
    assert _angdiff(pose.angle, a, np.pi) < np.radians(2)
    assert pose.elongation > 2


@pytest.mark.parametrize("angle_deg", [0, 30, 75, 120, 200, 290])
def test_canonicalisation_undoes_a_known_rotation_including_direction(angle_deg):
    a = np.radians(angle_deg)
    rgb, mask = _hammer(a)
    rot = canonical_rotation(mask)
    assert _angdiff(rot, -a) < np.radians(2)  # the head (heavier end) ends up on the right
    out, out_mask = rotate_crop(rgb, mask, rot)
    h, w = out_mask.shape
    assert w > 2 * h  # horizontal now (the head makes it 45 px tall, 121 px long)
    # The red head is on the right half, the blue end on the left.
    red = (out[..., 0] > 150) & out_mask
    blue = (out[..., 2] > 150) & out_mask
    assert np.nonzero(red)[1].mean() > w / 2 > np.nonzero(blue)[1].mean()


def test_relative_rotation_between_two_views():
    _, m1 = _hammer(np.radians(20))
    _, m2 = _hammer(np.radians(110))
    # Candidate m2 must turn by -90 degrees to look like stored m1.
    assert _angdiff(relative_rotation(m2, m1), np.radians(-90)) < np.radians(2)


def test_rotate_crop_keeps_object_pixels_and_zero_background():
    rgb, mask = _hammer(np.radians(33))
    out, out_mask = rotate_crop(rgb, mask, np.radians(50))
    assert abs(out_mask.sum() - mask.sum()) / mask.sum() < 0.05
    assert (out[~out_mask] == 0).all()


def test_empty_mask_is_an_error():
    with pytest.raises(ValueError):
        mask_axis(np.zeros((10, 10), bool))
