"""Grasp transfer: the stored grasp follows the object to where it was found, or is refused."""

from dataclasses import replace

import numpy as np
import pytest

from graspdiagram.geometry import frame_from_axes, inverse, transform_points
from graspdiagram.imitation.grasp_clearance import struck_points
from graspdiagram.imitation.grasp_transfer import GraspTransferConfig, limit_tilt, plan_grasp
from graspdiagram.perception.segmentation.base import make_segment
from graspdiagram.perception.size_cue import segment_points_C
from graspdiagram.registration.grasp_from_hand import object_frame
from graspdiagram.station.arms import GEN3
from graspdiagram.values import LearnedObject, ParallelGrasp
from tests.box_scenes import (
    HAMMER,
    INTRINSICS,
    aligned_rotation,
    camera_above,
    learned_hammer,
    object_pose,
    render,
    segment_of,
    top_grasp,
)


def _find(obj, X_WO_true, X_WC, config=None):
    segment, depth = segment_of(HAMMER, X_WO_true, X_WC)
    return plan_grasp(obj, segment, depth, INTRINSICS, X_WC, aligned_rotation(obj, segment), config)


def _angle_deg(R_a, R_b) -> float:
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


@pytest.mark.parametrize("x, y, yaw, view", [
    (0.55, 0.12, 1.2, (0.0, 0.0)),
    (0.40, -0.15, -2.5, (0.02, -0.02)),
    (0.60, 0.00, 3.0, (-0.03, 0.0)),
])
def test_known_pose_and_rotation_round_trip(x, y, yaw, view):
    X_WO_reg_true = object_pose(0.45, 0.0, 0.3)
    X_OtrueG = top_grasp(-0.03, 0.018)
    obj = learned_hammer(X_WO_reg_true, camera_above((0.45, 0.0), 0.6), X_OtrueG)
    X_WO_new = object_pose(x, y, 0.3 + yaw)
    plan = _find(obj, X_WO_new, camera_above((x, y), 0.7, offset=view))
    assert plan.ok, plan.reason
    expected = X_WO_new @ X_OtrueG
    assert np.linalg.norm(plan.X_WG[:3, 3] - expected[:3, 3]) < 0.002
    assert _angle_deg(plan.X_WG[:3, :3], expected[:3, :3]) < 1.0
    # the approach pose backs off along the demonstrated approach (+Z_G points down here)
    assert plan.X_WPregrasp[2, 3] == pytest.approx(plan.X_WG[2, 3] + 0.10, abs=1e-6)
    assert plan.width == pytest.approx(0.044)


def test_out_of_reach_is_refused_with_the_reason():
    X_WO = object_pose(0.45, 0.0, 0.3)
    obj = learned_hammer(X_WO, camera_above((0.45, 0.0), 0.6), top_grasp(-0.03, 0.018))
    far = object_pose(0.95, 0.2, 0.3)
    plan = _find(obj, far, camera_above((0.95, 0.2), 0.7))
    assert not plan.ok
    assert "beyond its reach" in plan.reason and "move 'hammer' closer" in plan.reason
    assert plan.X_WG is None
    assert plan.details["reach_m"] > GraspTransferConfig().max_reach
    # the same place is fine for an arm that reaches farther
    assert _find(obj, far, camera_above((0.95, 0.2), 0.7), GraspTransferConfig(arm_reach=1.255)).ok


def test_fingers_into_the_table_are_refused_with_the_reason():
    X_WO = object_pose(0.45, 0.0, 0.3)
    low = learned_hammer(X_WO, camera_above((0.45, 0.0), 0.6), top_grasp(-0.03, 0.004))
    plan = _find(low, object_pose(0.5, 0.1, 1.0), camera_above((0.5, 0.1), 0.7))
    assert not plan.ok
    assert "into the table" in plan.reason
    assert plan.details["lowest_fingertip_z"] < 0.005


def test_a_record_without_its_registration_pose_is_refused():
    X_WO = object_pose(0.45, 0.0, 0.3)
    obj = learned_hammer(X_WO, camera_above((0.45, 0.0), 0.6), top_grasp(-0.03, 0.018), extra=False)
    plan = _find(obj, X_WO, camera_above((0.45, 0.0), 0.6))
    assert not plan.ok and "teach the object again" in plan.reason


def test_the_fingers_open_only_as_wide_as_the_object_is_across_plus_a_clearance():
    # The hammer's handle is 0.024 m across where it is grasped; its head, 0.08 m across, lies
    # beyond the fingers' reach along +X_G and does not count.
    X_WO = object_pose(0.45, 0.0, 0.3)
    X_OtrueG = top_grasp(-0.03, 0.018)
    wide = learned_hammer(X_WO, camera_above((0.45, 0.0), 0.6), X_OtrueG, width=0.12)
    plan = _find(wide, object_pose(0.5, 0.05, 1.0), camera_above((0.5, 0.05), 0.7))
    clearance = GraspTransferConfig().approach_clearance
    assert plan.details["width_across_m"] == pytest.approx(0.024, abs=0.004)
    assert plan.approach_width == pytest.approx(plan.details["width_across_m"] + 2 * clearance)
    narrow = learned_hammer(X_WO, camera_above((0.45, 0.0), 0.6), X_OtrueG, width=0.04)
    plan = _find(narrow, object_pose(0.5, 0.05, 1.0), camera_above((0.5, 0.05), 0.7))
    assert plan.approach_width == pytest.approx(0.04)  # never wider than the taught grasp


def test_a_grasp_a_few_millimetres_too_low_is_raised_clear_of_the_table():
    X_WO = object_pose(0.45, 0.0, 0.3)
    # G 0.014 m up: the fingertips (0.011 past G on the 2F-85) end 3 mm up, 2 mm under the 5 mm margin
    low = learned_hammer(X_WO, camera_above((0.45, 0.0), 0.6), top_grasp(-0.03, 0.014))
    plan = _find(low, object_pose(0.5, 0.1, 1.0), camera_above((0.5, 0.1), 0.7))
    assert plan.ok, plan.reason
    assert plan.details["raised_m"] == pytest.approx(0.003, abs=0.0015)
    assert plan.details["lowest_fingertip_z"] == pytest.approx(GraspTransferConfig().table_margin)
    assert plan.X_WPregrasp[2, 3] == pytest.approx(plan.X_WG[2, 3] + 0.10, abs=1e-6)


def test_a_leaning_approach_is_turned_upright_about_the_closing_axis():
    lean = np.radians(25.0)
    y = np.array([0.0, 1.0, 0.0])
    z = np.array([np.sin(lean), 0.0, -np.cos(lean)])  # leaning 25 deg toward +x
    X = frame_from_axes(np.cross(y, z), y, z, np.array([0.5, 0.0, 0.03]))
    upright = limit_tilt(X, 0.0)
    assert np.allclose(upright[:3, 2], [0, 0, -1]) and np.allclose(upright[:3, 1], y)
    assert np.allclose(upright[:3, 3], X[:3, 3])
    ten = limit_tilt(X, 10.0)
    assert np.degrees(np.arccos(-ten[2, 2])) == pytest.approx(10.0) and ten[0, 2] > 0  # same side
    assert np.allclose(limit_tilt(X, None), X) and np.allclose(limit_tilt(X, 30.0), X)
    assert np.allclose(ten[:3, :3] @ ten[:3, :3].T, np.eye(3))


def _with_neighbour(X_WO, neighbour, X_WN, X_WC):
    """(segment of the hammer, depth) with another box-made object at X_WN in the same view."""
    d_h, m_h = render(HAMMER, X_WO, X_WC)
    d_n, m_n = render(neighbour, X_WN, X_WC)
    depth = np.minimum(d_h, d_n)
    mask = m_h & (d_h <= d_n)
    rgb = np.zeros((INTRINSICS.height, INTRINSICS.width, 3), np.uint8)
    rgb[mask] = (180, 60, 40)
    return make_segment(mask, rgb, depth, INTRINSICS), depth


def test_a_grasp_whose_palm_would_strike_a_tall_neighbour_moves_along_the_object_to_clear_it():
    X_WO_reg = object_pose(0.45, 0.0, 0.0)
    X_OtrueG = top_grasp(-0.03, 0.018)
    obj = learned_hammer(X_WO_reg, camera_above((0.45, 0.0), 0.6), X_OtrueG)
    X_WO = object_pose(0.5, 0.0, 0.0)  # the handle along +x, grasped at x = 0.47
    tall = [((0.0, 0.0, 0.05), (0.02, 0.02, 0.05))]  # 10 cm high, beside the handle at the grasp
    X_WN = object_pose(0.47, 0.055, 0.0)
    X_WC = camera_above((0.5, 0.0), 0.6)
    segment, depth = _with_neighbour(X_WO, tall, X_WN, X_WC)
    config = GraspTransferConfig(gripper=GEN3.gripper)
    rotation = aligned_rotation(obj, segment)
    taught = plan_grasp(obj, segment, depth, INTRINSICS, X_WC, rotation, replace(config, clearance=None))
    assert taught.ok and np.linalg.norm(taught.X_WG[:3, 3] - (X_WO @ X_OtrueG)[:3, 3]) < 0.003
    plan = plan_grasp(obj, segment, depth, INTRINSICS, X_WC, rotation, config)
    assert plan.ok, plan.reason
    assert plan.details["struck_points_taught"] > 50  # the palm (130 mm across) on the 10 cm box
    assert plan.details["struck_points"] <= config.clearance.free_points
    # still across the handle (0.024 m; its head is 0.08 m), at most a little wider where turned
    assert 0.02 < plan.details["width_across_m"] <= taught.details["width_across_m"] + config.clearance.max_extra_width
    # moved along the handle toward the hammer's middle (not out to its end, where it would swing)
    middle = transform_points(X_WC, segment_points_C(segment, depth, INTRINSICS)).mean(axis=0)
    assert np.linalg.norm(plan.X_WG[:3, 3] - taught.X_WG[:3, 3]) <= 0.05
    assert abs(plan.X_WG[0, 3] - middle[0]) <= abs(taught.X_WG[0, 3] - middle[0]) + 0.01
    assert plan.X_WG[2, 3] == pytest.approx(taught.X_WG[2, 3])
    assert "to clear a neighbour" in plan.adjustments() and taught.adjustments() == ""


def test_struck_points_counts_what_lies_under_the_fingers_and_the_palm_only():
    gripper = GEN3.gripper
    X_WG = frame_from_axes(np.array([1.0, 0, 0]), np.array([0, -1.0, 0]), np.array([0, 0, -1.0]),
                           np.array([0.5, 0.0, 0.02]))  # from above, closing along y
    width = 0.04
    beside_finger = [0.5, 0.5 * width + 0.005, 0.025]  # in the finger's footprint, above its tip
    under_tip = [0.5, 0.5 * width + 0.005, 0.0]  # the same footprint, below the tip: not struck
    palm_only = [0.5, 0.05, 0.07]  # beyond the finger, under the palm, above its face
    low_beside = [0.5, 0.05, 0.05]  # beyond the finger, lower than the palm's face
    far = [0.6, 0.0, 0.1]
    points = np.array([beside_finger, under_tip, palm_only, low_beside, far])
    hit = [struck_points(points[i:i + 1], X_WG, width, gripper, 0.0) for i in range(len(points))]
    assert hit == [1, 0, 1, 0, 0]


def test_a_grasp_the_taught_opening_could_not_go_round_is_turned_by_the_matchers_ambiguity():
    # A box 0.03 x 0.09 m taught with a pinch across its width: if the Matcher's rotation is a
    # quarter turn off (a near-symmetric outline), the transferred grasp closes along its length,
    # 0.09 m > the 0.05 m the person's fingers opened; the plan turns it back.
    box = [((0.0, 0.0, 0.02), (0.045, 0.015, 0.02))]
    X_WO_reg = object_pose(0.45, 0.0, 0.4)
    X_WC_reg = camera_above((0.45, 0.0), 0.6)
    segment, depth = segment_of(box, X_WO_reg, X_WC_reg)
    X_WO = object_frame(transform_points(X_WC_reg, segment_points_C(segment, depth, INTRINSICS)))
    X_OG = inverse(X_WO) @ X_WO_reg @ top_grasp(0.0, 0.03)  # the closing axis across the width
    K = INTRINSICS
    obj = LearnedObject("box", np.zeros(4, np.float32), segment.crop_rgb, segment.crop_mask, segment.principal_axis,
                        grasp=ParallelGrasp(X_OG, 0.05),
                        extra={"X_WO": X_WO.tolist(), "X_WC_object": X_WC_reg.tolist(),
                               "intrinsics": [K.width, K.height, K.fx, K.fy, K.cx, K.cy]})
    X_WO_new = object_pose(0.5, 0.05, 1.1)
    X_WC = camera_above((0.5, 0.05), 0.6)
    found, depth = segment_of(box, X_WO_new, X_WC)
    right = plan_grasp(obj, found, depth, INTRINSICS, X_WC, aligned_rotation(obj, found))
    assert right.ok and "rotation_turned_deg" not in right.details
    assert right.details["width_across_m"] == pytest.approx(0.03, abs=0.004)
    wrong = plan_grasp(obj, found, depth, INTRINSICS, X_WC, aligned_rotation(obj, found) + np.pi / 2)
    assert wrong.ok and abs(wrong.details["rotation_turned_deg"]) == 90.0
    assert wrong.details["width_across_m"] == pytest.approx(0.03, abs=0.004)
    assert abs(wrong.X_WG[:3, 1] @ right.X_WG[:3, 1]) > 0.99  # the same closing axis
    assert "did not go round it" in wrong.adjustments()


def test_the_robots_own_pixels_are_never_a_neighbour_in_the_way():
    X_WO_reg = object_pose(0.45, 0.0, 0.0)
    X_OtrueG = top_grasp(-0.03, 0.018)
    obj = learned_hammer(X_WO_reg, camera_above((0.45, 0.0), 0.6), X_OtrueG)
    X_WO, X_WC = object_pose(0.5, 0.0, 0.0), camera_above((0.5, 0.0), 0.6)
    tall = [((0.0, 0.0, 0.05), (0.02, 0.02, 0.05))]
    segment, depth = _with_neighbour(X_WO, tall, object_pose(0.47, 0.055, 0.0), X_WC)
    _, robot = render(tall, object_pose(0.47, 0.055, 0.0), X_WC)  # say the tall box were the gripper
    plan = plan_grasp(obj, segment, depth, INTRINSICS, X_WC, aligned_rotation(obj, segment),
                      GraspTransferConfig(gripper=GEN3.gripper), robot_mask=robot)
    assert plan.ok and plan.details["struck_points_taught"] == 0 and plan.adjustments() == ""
