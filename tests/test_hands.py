"""Hand landmarks: MediaPipe on real photos, 3D lifting, the CLI and the LeafSystem."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspdiagram.cli import main
from graspdiagram.perception.hands.mediapipe_tracker import (
    MediaPipeConfig,
    MediaPipeHandTracker,
    lift_to_3d,
)
from graspdiagram.registration.files import read_rgb
from graspdiagram.values import (
    INDEX_MCP,
    INDEX_TIP,
    MIDDLE_MCP,
    MIDDLE_TIP,
    PINKY_MCP,
    PINKY_TIP,
    RING_MCP,
    RING_TIP,
    WRIST,
    CameraIntrinsics,
    HandLandmarks,
)


@pytest.fixture(scope="module")
def tracker():
    t = MediaPipeHandTracker()
    yield t
    t.close()


@pytest.fixture(scope="module")
def photos(shared_data):
    paths = sorted((shared_data / "hands").glob("*.jpg"))
    if not paths:
        pytest.skip("no hand photos in shared data")
    return paths


def test_one_hand_with_21_landmarks_inside_each_photo(tracker, photos):
    for path in photos:
        rgb = read_rgb(path)
        hands = tracker.detect(rgb)
        assert len(hands) == 1, path.name
        hand = hands[0]
        assert hand.pixels.shape == (21, 2) and hand.relative_z.shape == (21,)
        h, w = rgb.shape[:2]
        assert (hand.pixels[:, 0] >= 0).all() and (hand.pixels[:, 0] < w).all(), path.name
        assert (hand.pixels[:, 1] >= 0).all() and (hand.pixels[:, 1] < h).all(), path.name
        assert hand.handedness in ("Left", "Right")
        assert 0.5 < hand.score <= 1.0
        assert hand.hand_shape is not None and hand.hand_shape.shape == (21, 3)
        assert hand.points_C is None  # no depth given


def test_open_hands_have_fingertips_beyond_their_knuckles(tracker, photos):
    # "four": index to pinky extended (the thumb is folded), so each of those tips lies
    # farther from the wrist than its knuckle; a fist ("rock") curls the middle and ring.
    fours = [p for p in photos if p.name.startswith("four")]
    assert fours
    for path in fours:
        hand = tracker.detect(read_rgb(path))[0]
        px = hand.pixels
        for tip, mcp in ((INDEX_TIP, INDEX_MCP), (MIDDLE_TIP, MIDDLE_MCP), (RING_TIP, RING_MCP),
                         (PINKY_TIP, PINKY_MCP)):
            d_tip = np.linalg.norm(px[tip] - px[WRIST])
            d_mcp = np.linalg.norm(px[mcp] - px[WRIST])
            assert d_tip > 1.3 * d_mcp, (path.name, tip)
    for path in [p for p in photos if p.name.startswith("rock")]:
        hand = tracker.detect(read_rgb(path))[0]
        px = hand.pixels
        for tip, mcp in ((MIDDLE_TIP, MIDDLE_MCP), (RING_TIP, RING_MCP)):
            assert np.linalg.norm(px[tip] - px[WRIST]) < 1.3 * np.linalg.norm(px[mcp] - px[WRIST])


def test_handedness_follows_the_camera_convention(tracker, photos):
    rgb = read_rgb(photos[0])
    plain = tracker.detect(rgb)[0].handedness
    mirrored = MediaPipeHandTracker(MediaPipeConfig(image_is_mirrored=True))
    try:
        assert mirrored.detect(rgb)[0].handedness != plain
    finally:
        mirrored.close()


def test_no_hand_gives_nothing_and_the_cli_says_so(tracker, tmp_path, capsys):
    import cv2

    rng = np.random.default_rng(0)
    blank = np.full((240, 320, 3), 180, np.uint8) + rng.integers(0, 10, (240, 320, 3), dtype=np.uint8)
    assert tracker.detect(blank) == []
    path = tmp_path / "empty.png"
    cv2.imwrite(str(path), blank)
    assert main(["hands", str(path)]) == 2
    err = capsys.readouterr().err
    assert "no hand found" in err and "fix:" in err


def test_cli_json_lists_21_pixel_landmarks(photos, capsys):
    assert main(["hands", str(photos[0]), "--json", "-"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert len(payload["landmarks"]) == 21
    assert payload["handedness"] in ("Left", "Right") and 0 < payload["score"] <= 1
    first = payload["landmarks"][0]
    assert set(first) >= {"x", "y", "z"} and first["z"] == 0.0  # z relative to the wrist
    assert 0 <= first["x"] < payload["width"] and 0 <= first["y"] < payload["height"]


def test_bad_image_path_is_a_clear_error(capsys, tmp_path):
    assert main(["hands", str(tmp_path / "missing.jpg")]) == 2
    assert "does not exist" in capsys.readouterr().err


def _synthetic_hand(rng):
    """A hand shape placed 0.6 m in front of a camera, its pixels, and a depth image of it."""
    K = CameraIntrinsics.from_fov_y(320, 240, np.radians(50))
    shape = rng.normal(0, 0.03, (21, 3))
    shape -= shape.mean(axis=0)
    t = np.array([0.02, -0.01, 0.6])
    points = shape + t
    pixels = K.project(points)
    depth = np.full((240, 320), 0.9, np.float32)  # the table behind the hand
    for (u, v), z in zip(pixels, points[:, 2]):
        depth[int(round(v)) - 2 : int(round(v)) + 3, int(round(u)) - 2 : int(round(u)) + 3] = z
    return K, shape, points, pixels, depth


def test_lift_to_3d_uses_the_depth_and_trusts_the_shape_where_depth_disagrees():
    rng = np.random.default_rng(3)
    K, shape, points, pixels, depth = _synthetic_hand(rng)
    # the index tip is hidden behind an object 4 cm nearer the camera
    u, v = np.round(pixels[INDEX_TIP]).astype(int)
    depth[v - 2 : v + 3, u - 2 : u + 3] = points[INDEX_TIP, 2] - 0.04
    hand = HandLandmarks(pixels=pixels, relative_z=np.zeros(21), handedness="Right", score=1.0,
                         hand_shape=shape + rng.normal(0, 0.001, shape.shape))
    lifted = lift_to_3d(hand, depth, K, MediaPipeConfig())
    err = np.linalg.norm(lifted - points, axis=1)
    assert err.max() < 0.005, err.round(4)


def test_tracker_system_outputs_the_hand_of_a_photo(photos):
    from pydrake.systems.sensors import ImageRgba8U

    from graspdiagram.perception.hands.system import MediaPipeHandTrackerSystem

    rgb = read_rgb(photos[0])
    from graspdiagram.offload import OffloadConfig

    system = MediaPipeHandTrackerSystem(offload=OffloadConfig())  # no latency modelled
    context = system.CreateDefaultContext()
    image = ImageRgba8U(rgb.shape[1], rgb.shape[0])
    image.mutable_data[:, :, :3] = rgb
    image.mutable_data[:, :, 3] = 255
    system.GetInputPort("color_image").FixValue(context, image)
    assert system.GetOutputPort("hand_landmarks").Eval(context) == []  # before any update
    system.ExecuteForcedEvents(context, publish=False)
    hands = system.GetOutputPort("hand_landmarks").Eval(context)
    assert len(hands) == 1 and hands[0].pixels.shape == (21, 2)
