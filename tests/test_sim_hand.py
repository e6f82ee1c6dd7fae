"""The simulated person: hand model, posing a pinch on an object, the simulated tracker, and
the grasp the registration derives from it."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from graspdiagram.geometry import look_at
from graspdiagram.paths import models_dir
from graspdiagram.perception.hands import hand_model
from graspdiagram.perception.hands.sim_tracker import SimHandTracker, SimTrackerConfig
from graspdiagram.simulated.demonstration import simulate_demonstration
from graspdiagram.values import INDEX_TIP, THUMB_TIP

X_WO = RigidTransform(RollPitchYaw(0, 0, 0.6), [0.5, 0.02, 0.0])
X_WC = look_at([0.25, -0.3, 0.5], [0.5, 0.02, 0.03])


@pytest.fixture(scope="module")
def demo():
    return simulate_demonstration("screwdriver", X_WO, X_WC)


def test_shipped_hand_model_matches_its_generator():
    assert (models_dir() / "hand" / "hand.sdf").read_text() == hand_model.hand_sdf()
    assert (models_dir() / "hand" / "README.md").is_file()


def test_hand_model_has_the_21_keypoint_frames_and_finger_joints():
    from pydrake.multibody.plant import MultibodyPlant

    from graspdiagram.simulated.hand import add_hand

    plant = MultibodyPlant(0.0)
    hand = add_hand(plant)
    plant.Finalize()
    assert len(hand_model.KEYPOINT_NAMES) == 21
    for name in hand_model.KEYPOINT_NAMES:
        plant.GetFrameByName(name, hand)
    assert len(hand_model.joint_names()) == 16
    for name in hand_model.joint_names():
        assert plant.GetJointByName(name, hand).type_name() == "revolute"
    # flat hand: every finger tip is farther from the wrist than its knuckle
    context = plant.CreateDefaultContext()
    from graspdiagram.simulated.hand import hand_keypoints_W

    kp = hand_keypoints_W(plant, context, hand)
    for tip, mcp in ((8, 5), (12, 9), (16, 13), (20, 17)):
        assert np.linalg.norm(kp[tip] - kp[0]) > np.linalg.norm(kp[mcp] - kp[0])


def test_hand_pinches_the_object_and_is_visible(demo):
    # the tips are where the person meant them: on the object's two sides
    assert np.linalg.norm(demo.keypoints_W[THUMB_TIP] - demo.target.thumb_W) < 1e-3
    assert np.linalg.norm(demo.keypoints_W[INDEX_TIP] - demo.target.index_W) < 1e-3
    # the hand shows in the grasp image (not in the object image), skin-coloured
    gi, oi = demo.grasp_images, demo.object_images
    hand_px = ~np.isin(gi.label, list(oi.labels.values()) + [1]) & (gi.label < 32000)
    assert hand_px.sum() > 1500
    mean = gi.color[hand_px].mean(axis=0)
    assert mean[0] > mean[1] > mean[2]  # skin: red over green over blue
    assert not (~np.isin(oi.label, list(oi.labels.values()) + [1]) & (oi.label < 32000)).any()


def test_sim_tracker_reports_the_keypoints_as_mediapipe_would(demo):
    (hand,) = demo.hands
    K = demo.grasp_images.intrinsics
    X_CW = demo.X_WC.inverse()
    expected_C = np.array([X_CW @ p for p in demo.keypoints_W])
    assert np.allclose(hand.points_C, expected_C, atol=1e-9)
    assert np.allclose(hand.pixels, K.project(expected_C), atol=1e-6)
    assert hand.relative_z[0] == 0.0 and hand.handedness == "Right"
    noisy = SimHandTracker(SimTrackerConfig(pixel_noise=2.0, point_noise=0.003, seed=1))
    (nh,) = noisy.landmarks_from_points(demo.keypoints_W, demo.X_WC, K)
    err = np.linalg.norm(nh.points_C - expected_C, axis=1)
    assert 0.001 < np.median(err) < 0.01


def test_pixel_noise_moves_the_3d_points_with_the_pixels(demo):
    # what registration reads (points_C) carries the image error, at the points' true depths
    K = demo.grasp_images.intrinsics
    exact = SimHandTracker().landmarks_from_points(demo.keypoints_W, demo.X_WC, K)[0]
    (nh,) = SimHandTracker(SimTrackerConfig(pixel_noise=4.0, seed=2)).landmarks_from_points(
        demo.keypoints_W, demo.X_WC, K)
    assert np.allclose(nh.points_C[:, 2], exact.points_C[:, 2])
    assert np.allclose(K.project(nh.points_C), nh.pixels, atol=1e-6)
    moved_px = np.linalg.norm(nh.pixels - exact.pixels, axis=1)
    assert 2.0 < np.median(moved_px) < 8.0 and np.linalg.norm(nh.points_C - exact.points_C, axis=1).min() > 0


def test_registration_grasp_is_within_1cm_of_the_pinch(demo):
    from graspdiagram.registration.grasp_from_hand import transfer_grasp
    from graspdiagram.registration.register import register_object

    class NoEncoder:  # the name encoding is tested in test_registration.py
        model_id = "none"

        def encode(self, texts):
            return np.ones((len(texts), 4), np.float32) / 2

    oi, gi = demo.object_images, demo.grasp_images
    result = register_object("screwdriver", oi.color, gi.color, oi.depth, gi.depth, oi.intrinsics,
                             oi.X_WC, gi.X_WC, encoder=NoEncoder(), hands=demo.hands)
    X_WG = transfer_grasp(result.learned.grasp, result.X_WO)
    assert np.linalg.norm(X_WG[:3, 3] - demo.pinch_point_W) < 0.01
    # the closing axis runs thumb -> index, the approach points from the palm into the pinch
    y = demo.keypoints_W[INDEX_TIP] - demo.keypoints_W[THUMB_TIP]
    assert X_WG[:3, 1] @ y / np.linalg.norm(y) > 0.999
    assert X_WG[:3, 2] @ (demo.pinch_point_W - demo.keypoints_W[0]) > 0
    # the width opens past the fingers' distance
    assert result.learned.grasp.width > np.linalg.norm(y)
    # O sits on the object: its origin within the object's footprint, +Z up
    assert np.linalg.norm(result.X_WO[:2, 3] - X_WO.translation()[:2]) < 0.08
    assert result.X_WO[:3, 2] @ [0, 0, 1] > 0.999


def test_sim_tracker_system_in_a_diagram(demo):
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from graspdiagram.simulated.hand import add_hand, default_poser, set_hand_pose
    from graspdiagram.perception.hands.system import SimHandTrackerSystem

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    hand = add_hand(plant)
    plant.Finalize()
    K = demo.grasp_images.intrinsics
    tracker = builder.AddSystem(SimHandTrackerSystem(plant, hand, K, X_WC=demo.X_WC, period=0.05))
    builder.Connect(plant.get_body_poses_output_port(), tracker.GetInputPort("body_poses"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    set_hand_pose(plant, plant.GetMyMutableContextFromRoot(context), hand,
                  default_poser().pose_for(demo.target))
    tracker_context = tracker.GetMyMutableContextFromRoot(context)
    tracker.ExecuteForcedEvents(tracker_context, publish=False)
    (seen,) = tracker.GetOutputPort("hand_landmarks").Eval(tracker_context)
    assert np.allclose(seen.pixels, demo.hands[0].pixels, atol=1e-6)
    asked = tracker.GetOutputPort("result").Eval(tracker_context).sequence
    # switched off (the supervisor waits for no grasp): nothing more is tracked
    tracker.GetInputPort("enabled").FixValue(tracker_context, False)
    tracker.ExecuteForcedEvents(tracker_context, publish=False)
    assert tracker.GetOutputPort("result").Eval(tracker_context).sequence == asked
    tracker.GetInputPort("enabled").FixValue(tracker_context, True)
    tracker.ExecuteForcedEvents(tracker_context, publish=False)
    assert tracker.GetOutputPort("result").Eval(tracker_context).sequence == asked + 1
    assert len(tracker.GetOutputPort("hand_landmarks").Eval(tracker_context)) == 1


def test_hand_mask_keeps_the_hand_out_of_the_prompted_segment(demo):
    from graspdiagram.perception.hands.hand_mask import hand_mask_from_landmarks
    from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter
    from graspdiagram.registration.register import pinch_pixels

    gi, oi = demo.grasp_images, demo.object_images
    hand_px = ~np.isin(gi.label, list(oi.labels.values()) + [1]) & (gi.label < 32000)
    (hand,) = demo.hands
    mask = hand_mask_from_landmarks(hand, gi.color.shape[:2], rgb=gi.color)
    # the hand around its landmarks is covered (the forearm stub far from them mostly, too)
    import cv2

    near = np.zeros(mask.shape, np.uint8)
    cv2.fillConvexPoly(near, cv2.convexHull(np.round(hand.pixels).astype(np.int32)), 1)
    near = cv2.dilate(near, np.ones((3, 3), np.uint8), iterations=15) > 0
    assert (mask & hand_px & near).sum() / (hand_px & near).sum() > 0.9
    assert (mask & hand_px).sum() / hand_px.sum() > 0.6
    assert (mask & ~hand_px).sum() < 0.1 * mask.sum()  # and little else
    prompts = pinch_pixels(demo.keypoints_W, gi.X_WC.GetAsMatrix4(), gi.intrinsics)
    (seg,) = TabletopSegmenter().segment(gi.color, gi.depth, gi.intrinsics, points=prompts,
                                         exclude_mask=mask)
    assert (seg.mask & hand_px).sum() < 0.05 * seg.mask.sum()
    obj = gi.label == gi.labels["screwdriver"]
    assert (seg.mask & obj).sum() > 0.8 * seg.mask.sum()
