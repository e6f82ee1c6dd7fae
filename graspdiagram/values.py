"""The value types every layer shares: camera intrinsics, segments, hand landmarks, grasps, and
what the object store holds (learned objects, demonstrations).

Plain dataclasses and constants only (numpy, nothing of graspdiagram): perception makes them,
registration and single_demo combine them, the store keeps them, so none of those packages has
to import another to name a value.

Frames follow Drake: camera frame C has +X right, +Y down, +Z forward (optical axis); pixel
(u, v) counts columns from the left and rows from the top.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# MediaPipe hand key-point indices (the 21-point topology every tracker here reports).
WRIST = 0
THUMB_CMC, THUMB_MCP, THUMB_IP, THUMB_TIP = 1, 2, 3, 4
INDEX_MCP, INDEX_PIP, INDEX_DIP, INDEX_TIP = 5, 6, 7, 8
MIDDLE_MCP, MIDDLE_PIP, MIDDLE_DIP, MIDDLE_TIP = 9, 10, 11, 12
RING_MCP, RING_PIP, RING_DIP, RING_TIP = 13, 14, 15, 16
PINKY_MCP, PINKY_PIP, PINKY_DIP, PINKY_TIP = 17, 18, 19, 20
NUM_HAND_LANDMARKS = 21
FINGER_TIPS = (THUMB_TIP, INDEX_TIP, MIDDLE_TIP, RING_TIP, PINKY_TIP)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an image of `width` x `height` pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @staticmethod
    def from_fov_y(width: int, height: int, fov_y: float) -> "CameraIntrinsics":
        """Square pixels, principal point at the image centre (Drake's CameraInfo convention)."""
        f = 0.5 * height / np.tan(0.5 * fov_y)
        return CameraIntrinsics(width, height, f, f, width / 2.0 - 0.5, height / 2.0 - 0.5)

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def backproject(self, u: np.ndarray, v: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Pixels and depths (metres along +Z) to points in C, shape (..., 3)."""
        u, v, z = np.asarray(u, float), np.asarray(v, float), np.asarray(depth, float)
        return np.stack([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], axis=-1)

    def project(self, p_C: np.ndarray) -> np.ndarray:
        """Points in C, shape (..., 3), to pixels (..., 2)."""
        p = np.asarray(p_C, float)
        return np.stack(
            [self.fx * p[..., 0] / p[..., 2] + self.cx, self.fy * p[..., 1] / p[..., 2] + self.cy],
            axis=-1,
        )


@dataclass
class Segment:
    """One object candidate cut out of a camera image.

    `mask` covers the whole image; `crop_rgb`/`crop_mask` are its bounding box with the
    background zeroed (what the matcher sees). `principal_axis` is the image-plane angle (rad,
    in [-pi/2, pi/2)) of the mask's major inertia axis, measured from +u toward +v.
    """

    mask: np.ndarray  # (H, W) bool
    bbox: tuple[int, int, int, int]  # u0, v0, u1, v1 (exclusive ends)
    crop_rgb: np.ndarray  # (h, w, 3) uint8, background zero
    crop_mask: np.ndarray  # (h, w) bool
    centroid_px: np.ndarray  # (2,) u, v
    principal_axis: float
    centroid_C: np.ndarray | None = None  # (3,) metres in the camera frame, from depth
    axis_C: np.ndarray | None = None  # (3,) unit major axis in the camera frame, from depth
    score: float = 1.0
    source: str = ""  # which segmenter made it


@dataclass
class HandLandmarks:
    """21 MediaPipe-topology key points of one hand in one image."""

    pixels: np.ndarray  # (21, 2) u, v
    relative_z: np.ndarray  # (21,) depth relative to the wrist, MediaPipe's units
    handedness: str  # "Left" or "Right"
    score: float
    points_C: np.ndarray | None = None  # (21, 3) metres in the camera frame, from depth
    # (21, 3) metres, the hand's own shape (MediaPipe "world landmarks": camera-aligned axes,
    # origin near the hand's centre); None where the tracker has no such estimate
    hand_shape: np.ndarray | None = None


@dataclass
class ParallelGrasp:
    """A parallel-gripper grasp: the grasp frame G in some frame F, plus the opening width.

    G's origin is the point midway between the finger pads; +Z_G is the approach direction
    (from the palm toward the object) and +Y_G is the axis the fingers close along. The
    stations' `ee_pose` and `ee_pose_command` use this same frame for both arms.
    """

    X_FG: np.ndarray  # (4, 4) homogeneous transform
    width: float  # metres between the pads when touching the object
    frame: str = "object"  # what F is: "object", "world", "camera"
    extra: dict = field(default_factory=dict)


@dataclass
class LearnedObject:
    """One object the robot knows (seed 000's registration): name encoding, segmented image and
    mask, hand landmarks relative to the object, the grasp derived from them."""

    name: str
    name_embedding: np.ndarray  # (D,) float32, unit norm, from the sentence encoder
    image_rgb: np.ndarray  # (h, w, 3) uint8: the segmented object, background zero
    mask: np.ndarray  # (h, w) bool, same size as image_rgb
    principal_axis: float  # image-plane inertia-axis angle of the mask (rad), for alignment
    method: str = "imitation"  # "imitation" or "single-demo"
    hand_landmarks_O: np.ndarray | None = None  # (21, 3) metres, in the object frame O
    grasp: ParallelGrasp | None = None  # gripper frame G in O, and the width
    learned_at: float = 0.0  # unix seconds
    embedding_model: str = ""  # which encoder made name_embedding
    extra: dict = field(default_factory=dict)  # JSON-serialisable details
    id: int | None = None


@dataclass
class Demonstration:
    """One kinesthetic demonstration (seed 001): hover and grasp poses, gripper action, hover
    camera frame, trained weights."""

    object_name: str
    arm: str  # "panda" or "gen3"
    X_WHover: np.ndarray  # (4, 4) grasp frame G at the hover pose, in world
    X_WGrasp: np.ndarray  # (4, 4) grasp frame G where the gripper closed, in world
    gripper_width: float  # commanded width at the grasp (metres)
    gripper_force: float  # commanded force at the grasp (newtons)
    hover_rgb: np.ndarray  # (H, W, 3) uint8 wrist-camera frame at the hover pose
    weights_path: str | None = None  # safetensors file trained from this demonstration
    recorded_at: float = 0.0  # unix seconds
    extra: dict = field(default_factory=dict)
    id: int | None = None
