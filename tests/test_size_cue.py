"""The size cue: metric length and width of a segment from depth, and its comparison score."""

import numpy as np
import pytest

from graspdiagram.errors import PerceptionError
from graspdiagram.perception.size_cue import (
    SIZE_KEY,
    ObjectSize,
    measure_segment,
    size_similarity,
    stored_size,
)
from graspdiagram.values import LearnedObject
from tests.box_scenes import HAMMER, INTRINSICS, camera_above, object_pose, scaled, segment_of

UP = np.array([0.0, 0.0, 1.0])


def _measure(boxes, X_WO, X_WC):
    segment, depth = segment_of(boxes, X_WO, X_WC)
    return measure_segment(segment, depth, INTRINSICS, up_C=X_WC[:3, :3].T @ UP)


def test_length_and_width_of_a_box_seen_from_above():
    box = [((0.0, 0.0, 0.02), (0.10, 0.03, 0.02))]  # 20 cm x 6 cm x 4 cm
    X_WO = object_pose(0.5, 0.0, np.radians(30))
    size = _measure(box, X_WO, camera_above((0.5, 0.0), 0.6))
    assert size.length == pytest.approx(0.20, rel=0.05)
    assert size.width == pytest.approx(0.06, rel=0.10)


def test_same_object_at_two_distances_measures_the_same():
    X_WO = object_pose(0.5, 0.05, np.radians(-20))
    near = _measure(HAMMER, X_WO, camera_above((0.5, 0.05), 0.45))
    far = _measure(HAMMER, X_WO, camera_above((0.5, 0.05), 0.80, offset=(-0.15, 0.0)))
    assert far.length == pytest.approx(near.length, rel=0.05)
    assert far.width == pytest.approx(near.width, rel=0.05)
    assert size_similarity(far, near) > 0.9


def test_look_alikes_one_and_a_half_times_longer_are_told_apart():
    X_WO = object_pose(0.5, 0.0, np.radians(40))
    X_WC = camera_above((0.5, 0.0), 0.6)
    short = _measure(HAMMER, X_WO, X_WC)
    long_ = _measure(scaled(HAMMER, sx=1.5), X_WO, X_WC)
    assert long_.length / short.length == pytest.approx(1.5, rel=0.07)
    same = size_similarity(_measure(HAMMER, object_pose(0.45, -0.1, 1.0), X_WC), short)
    other = size_similarity(long_, short)
    assert same > 0.9
    assert other < 0.1


def test_stored_size_is_read_back_and_absent_from_old_records():
    new = LearnedObject("mug", np.zeros(4, np.float32), np.zeros((2, 2, 3), np.uint8),
                        np.ones((2, 2), bool), 0.0, extra={SIZE_KEY: ObjectSize(0.1, 0.05).as_dict()})
    old = LearnedObject("mug", np.zeros(4, np.float32), np.zeros((2, 2, 3), np.uint8),
                        np.ones((2, 2), bool), 0.0, extra={"bbox": [0, 0, 2, 2]})
    assert stored_size(new) == ObjectSize(0.1, 0.05)
    assert stored_size(old) is None


def test_too_few_depth_points_is_a_clear_error():
    segment, depth = segment_of(HAMMER, object_pose(0.5, 0.0, 0.0), camera_above((0.5, 0.0), 0.6))
    with pytest.raises(PerceptionError, match="too few to measure"):
        measure_segment(segment, np.zeros_like(depth), INTRINSICS)
