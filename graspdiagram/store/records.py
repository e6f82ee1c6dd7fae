"""What the object store holds, as plain dataclasses (no database types leak out).

`LearnedObject` is one object the robot knows (seed 000's registration: name encoding,
segmented image and mask, hand landmarks relative to the object, the grasp derived from them).
`Demonstration` is one kinesthetic demonstration (seed 001: hover and grasp poses, gripper
action, hover camera frame, trained weights).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspdiagram.perception.types import ParallelGrasp


@dataclass
class LearnedObject:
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
