"""Registration: two images to one stored object, and the cases that must store nothing."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from graspdiagram.errors import PerceptionError
from graspdiagram.geometry import look_at
from graspdiagram.perception.size_cue import stored_size
from graspdiagram.registration.grasp_from_hand import object_frame
from graspdiagram.registration.register import register_object
from graspdiagram.simulated.demonstration import simulate_demonstration
from graspdiagram.simulated.hand import default_poser, pinch_target_for_object
from graspdiagram.store import ObjectStore
from graspdiagram.values import INDEX_TIP, THUMB_TIP, Segment

X_WO = RigidTransform(RollPitchYaw(0, 0, -0.4), [0.48, -0.03, 0.0])
X_WC = look_at([0.75, 0.2, 0.5], [0.48, -0.03, 0.03])
DISTRACTORS = [("cup", RigidTransform([0.42, 0.14, 0.0])), ("battery", RigidTransform([0.6, -0.15, 0.0]))]


@pytest.fixture(scope="module")
def demo():
    return simulate_demonstration("mug", X_WO, X_WC, distractors=DISTRACTORS)


@pytest.fixture(scope="module")
def encoder():
    from graspdiagram.language.semantic import SentenceEncoder

    return SentenceEncoder()


@pytest.fixture
def store(tmp_path):
    with ObjectStore(tmp_path / "objects.db") as s:
        yield s


def _register(demo, store, encoder, **kw):
    oi, gi = demo.object_images, demo.grasp_images
    args = dict(object_rgb=oi.color, grasp_rgb=gi.color, object_depth=oi.depth,
                grasp_depth=gi.depth, intrinsics=oi.intrinsics, X_WC_object=oi.X_WC,
                X_WC_grasp=gi.X_WC, store=store, encoder=encoder, hands=demo.hands)
    args.update(kw)
    return register_object("mug", **args)


def test_registration_stores_every_field(demo, store, encoder):
    result = _register(demo, store, encoder)
    (stored,) = store.list_objects()
    assert stored.name == "mug" and stored.id == result.learned.id
    # name encoding: the sentence encoder's unit vector
    assert stored.name_embedding.shape == (384,)
    assert abs(np.linalg.norm(stored.name_embedding) - 1) < 1e-4
    assert np.allclose(stored.name_embedding, encoder.encode(["mug"])[0], atol=1e-5)
    assert stored.embedding_model
    # segmented image and mask: the mug, cut out, background zero
    assert stored.image_rgb.shape[:2] == stored.mask.shape and stored.mask.sum() > 500
    assert (stored.image_rgb[~stored.mask] == 0).all()
    oi = demo.object_images
    gt = oi.label == oi.labels["mug"]
    u0, v0, u1, v1 = stored.extra["bbox"]
    full = np.zeros_like(gt)
    full[v0:v1, u0:u1] = stored.mask
    assert (full & gt).sum() / (full | gt).sum() >= 0.9
    assert np.isfinite(stored.principal_axis)
    # landmarks and grasp in O (their values: test_landmarks_and_grasp_in_o_match_the_simulators_truth)
    assert stored.hand_landmarks_O.shape == (21, 3)
    assert stored.grasp.frame == "object" and stored.grasp.X_FG.shape == (4, 4)
    assert 0.03 < stored.grasp.width < 0.15
    assert stored.extra["handedness"] == "Right" and stored.method == "imitation"
    # the size cue's measurement (perception/size_cue.py), kept through the store
    size = stored_size(stored)
    assert size is not None and size == stored_size(result.learned)
    assert 0.04 < size.width <= size.length < 0.2


X_WC_OTHER = look_at([0.62, -0.40, 0.55], [0.48, -0.03, 0.05])  # the grasp image's camera


@pytest.fixture(scope="module")
def two_view_demo():
    """The same hand pose on the same mug, seen by two cameras: (object view, grasp view)."""
    target = pinch_target_for_object("mug", X_WO, tilt_toward=X_WC.translation())
    pose = default_poser().pose_for(target)
    object_view = simulate_demonstration("mug", X_WO, X_WC, distractors=DISTRACTORS, hand_pose=pose)
    grasp_view = simulate_demonstration("mug", X_WO, X_WC_OTHER, distractors=DISTRACTORS, hand_pose=pose)
    return object_view, grasp_view


def _true_object_points_W(images) -> np.ndarray:
    """The simulator's own mask of the mug, back-projected by hand through the pinhole model
    and the camera pose the test chose (no project code on this path)."""
    K = images.intrinsics
    vv, uu = np.nonzero((images.label == images.labels["mug"]) & np.isfinite(images.depth) & (images.depth > 0))
    z = images.depth[vv, uu].astype(float)
    p_C = np.stack([(uu - K.cx) * z / K.fx, (vv - K.cy) * z / K.fy, z], axis=1)
    R_WC, p_WC = X_WC.rotation().matrix(), X_WC.translation()
    return p_C @ R_WC.T + p_WC


def test_landmarks_and_grasp_in_o_match_the_simulators_truth(two_view_demo, encoder):
    """Object image from one camera, grasp image from another: a hand converted with the wrong
    camera, or any frame mix-up, puts the landmarks centimetres away from the truth, which
    comes from the simulator (the hand model's key points, the mug's label image)."""
    object_view, grasp_view = two_view_demo
    oi, gi = object_view.object_images, grasp_view.grasp_images
    result = register_object("mug", object_rgb=oi.color, grasp_rgb=gi.color, object_depth=oi.depth,
                             grasp_depth=gi.depth, intrinsics=oi.intrinsics, X_WC_object=X_WC,
                             X_WC_grasp=X_WC_OTHER, store=None, encoder=encoder, hands=grasp_view.hands)
    landmarks_O = result.learned.hand_landmarks_O
    truth_W = grasp_view.keypoints_W  # the hand model's key points in the plant
    points_W = _true_object_points_W(oi)
    centroid = points_W.mean(axis=0)
    # O: origin at the visible object's centroid, +Z up. Heights above that centroid and
    # distances from its vertical axis need no in-plane axis:
    rel = truth_W - centroid
    assert np.abs(landmarks_O[:, 2] - rel[:, 2]).max() < 0.005
    assert np.abs(np.linalg.norm(landmarks_O[:, :2], axis=1) - np.linalg.norm(rel[:, :2], axis=1)).max() < 0.005
    # In full, against O built on the true mask.
    X_WO_true_mask = object_frame(points_W)
    truth_O = (truth_W - X_WO_true_mask[:3, 3]) @ X_WO_true_mask[:3, :3]
    assert np.abs(landmarks_O - truth_O).max() < 0.008
    pinch_O = 0.5 * (truth_O[THUMB_TIP] + truth_O[INDEX_TIP])
    assert np.linalg.norm(result.learned.grasp.X_FG[:3, 3] - pinch_O) < 0.008


def test_no_hand_is_refused_and_nothing_is_written(demo, store, encoder):
    with pytest.raises(PerceptionError, match="no hand found"):
        _register(demo, store, encoder, hands=[])
    # MediaPipe on the rendered images: no hand found there either -> the same refusal
    from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeHandTracker

    tracker = MediaPipeHandTracker()
    try:
        with pytest.raises(PerceptionError, match="no hand found"):
            _register(demo, store, encoder, hands=None, tracker=tracker,
                      grasp_rgb=demo.object_images.color)
    finally:
        tracker.close()
    assert store.list_objects() == []


def test_hand_touching_nothing_is_refused(demo, store, encoder):
    from graspdiagram.perception.hands.sim_tracker import SimHandTracker

    # the same pinch, 12 cm away over the bare table
    shifted = demo.keypoints_W + np.array([0.0, -0.12, 0.0])
    hands = SimHandTracker().landmarks_from_points(shifted, demo.X_WC, demo.grasp_images.intrinsics)
    with pytest.raises(PerceptionError, match="touches no object"):
        _register(demo, store, encoder, hands=hands)
    # and a hand hovering 10 cm above the mug touches nothing either
    lifted = demo.keypoints_W + np.array([0.0, 0.0, 0.10])
    hands = SimHandTracker().landmarks_from_points(lifted, demo.X_WC, demo.grasp_images.intrinsics)
    with pytest.raises(PerceptionError, match="touches no object"):
        _register(demo, store, encoder, hands=hands)
    assert store.list_objects() == []


def test_empty_mask_is_refused(demo, store, encoder):
    class EmptySegmenter:
        name = "empty"

        def segment(self, rgb, depth=None, intrinsics=None, points=None, exclude_mask=None):
            mask = np.zeros(rgb.shape[:2], bool)
            return [Segment(mask=mask, bbox=(0, 0, 1, 1), crop_rgb=np.zeros((1, 1, 3), np.uint8),
                            crop_mask=np.zeros((1, 1), bool), centroid_px=np.zeros(2),
                            principal_axis=0.0)]

    with pytest.raises(PerceptionError, match="mask is empty"):
        _register(demo, store, encoder, segmenter=EmptySegmenter())
    assert store.list_objects() == []


def test_missing_depth_and_mismatched_inputs_are_clear_errors(demo, store, encoder):
    with pytest.raises(PerceptionError, match="depth image"):
        _register(demo, store, encoder, object_depth=None)
    with pytest.raises(PerceptionError, match="one image only"):
        _register(demo, store, encoder, X_WC_grasp=None)
    with pytest.raises(PerceptionError, match="same camera"):
        _register(demo, store, encoder, grasp_rgb=demo.grasp_images.color[::2, ::2])
    assert store.list_objects() == []


def test_without_camera_poses_up_comes_from_the_table(demo, encoder):
    """The camera frame as world: O's +Z is the fitted table normal, the grasp is the same."""
    result = _register(demo, None, encoder, X_WC_object=None, X_WC_grasp=None,
                       hands=[_in_camera(demo)])
    R_WC = demo.X_WC.rotation().matrix()
    up_C = R_WC.T @ np.array([0, 0, 1.0])
    assert result.X_WO[:3, 2] @ up_C > 0.999
    X_CG = result.X_WO @ result.learned.grasp.X_FG
    pinch_C = demo.X_WC.inverse() @ demo.pinch_point_W
    assert np.linalg.norm(X_CG[:3, 3] - pinch_C) < 0.01


def _in_camera(demo):
    return demo.hands[0]


def test_learn_command_refuses_files_without_a_hand(demo, tmp_path, capsys):
    import cv2

    from graspdiagram.cli import main

    oi = demo.object_images
    a, d = tmp_path / "a.png", tmp_path / "d.npy"
    cv2.imwrite(str(a), oi.color[:, :, ::-1])
    np.save(d, oi.depth)
    K = oi.intrinsics
    db = tmp_path / "cli.db"
    code = main(["learn", "mug", "--object-image", str(a), "--grasp-image", str(a), "--depth", str(d),
                 "--intrinsics", f"{K.fx},{K.fy},{K.cx},{K.cy}", "--store", str(db)])
    assert code == 2
    assert "no hand found" in capsys.readouterr().err
    with ObjectStore(db) as s:
        assert s.list_objects() == []
