"""A simulated demonstration: the two registration images, rendered, with a simulated person.

Image A shows the object (and any distractors) on the table; image B the same scene with the
hand model pinching the object. The simulated tracker reports the hand's key points in B.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from graspdiagram.geometry import random_view_of
from graspdiagram.perception.hands.sim_tracker import SimHandTracker, SimTrackerConfig
from graspdiagram.simulated.hand import (
    PinchConfig,
    PinchTarget,
    add_hand,
    default_poser,
    hand_keypoints_W,
    pinch_target_for_object,
    set_hand_pose,
)
from graspdiagram.simulated.scenes import ClutterConfig, generate_clutter_scene
from graspdiagram.station.scene import TabletopImages, render_tabletop
from graspdiagram.values import INDEX_TIP, THUMB_TIP, HandLandmarks


@dataclass
class SimDemonstration:
    object_name: str
    X_WO: RigidTransform  # the object's true pose
    X_WC: RigidTransform  # the camera (both images)
    object_images: TabletopImages  # without the hand
    grasp_images: TabletopImages  # with the hand pinching the object
    hands: list[HandLandmarks]  # what the simulated tracker saw in the grasp image
    keypoints_W: np.ndarray  # (21, 3) the hand's true key points
    target: PinchTarget
    distractors: list = field(default_factory=list)

    @property
    def pinch_point_W(self) -> np.ndarray:
        return 0.5 * (self.keypoints_W[THUMB_TIP] + self.keypoints_W[INDEX_TIP])


def simulate_demonstration(
    object_name: str,
    X_WO,
    X_WC,
    distractors: Sequence[tuple[str, object]] = (),
    tracker: SimTrackerConfig | None = None,
    pinch: PinchConfig | None = None,
    camera=None,
    hand_pose=None,
) -> SimDemonstration:
    """Renders both images; `hand_pose` overrides the pinch (e.g. a hand beside the object)."""
    eye = X_WC.translation()
    target = pinch_target_for_object(object_name, X_WO, tilt_toward=eye, config=pinch)
    pose = hand_pose if hand_pose is not None else default_poser().pose_for(target)
    objects = [(object_name, X_WO), *distractors]
    object_images = render_tabletop(objects, X_WC, camera=camera)
    held = {}

    def add(plant):
        held["hand"] = add_hand(plant)

    def pose_it(plant, context):
        set_hand_pose(plant, context, held["hand"], pose)
        held["keypoints"] = hand_keypoints_W(plant, context, held["hand"])

    grasp_images = render_tabletop(objects, X_WC, camera=camera, add_extra=add, set_extra=pose_it)
    hands = SimHandTracker(tracker).landmarks_from_points(
        held["keypoints"], X_WC, grasp_images.intrinsics
    )
    return SimDemonstration(object_name, X_WO, X_WC, object_images, grasp_images, hands,
                            held["keypoints"], target, list(distractors))


def random_demonstration(seed: int, names: Sequence[str], n_distractors: int = 2,
                         tracker: SimTrackerConfig | None = None) -> SimDemonstration:
    """A demonstration of a random object at a random pose, seen from a random viewpoint."""
    rng = np.random.default_rng(seed)
    name = names[int(rng.integers(len(names)))]
    X_WO = RigidTransform(RollPitchYaw(0, 0, rng.uniform(-math.pi, math.pi)),
                          [rng.uniform(0.4, 0.55), rng.uniform(-0.1, 0.1), 0.0])
    # Distractors: a small clutter scene kept clear of the object (shifted aside).
    others = [n for n in names if n != name]
    distractors = []
    if n_distractors:
        cfg = ClutterConfig(min_objects=n_distractors, max_objects=n_distractors,
                            touch_probability=0.0, stack_probability=0.0,
                            region=(0.3, 0.7, -0.35, 0.35), randomize_table_colour=False)
        scene = generate_clutter_scene(seed, others, cfg)
        p0 = X_WO.translation()
        for other, X in scene.objects:
            if np.linalg.norm(X.translation()[:2] - p0[:2]) > 0.14:
                distractors.append((other, X))
    view = random_view_of(X_WO.translation() + [0, 0, 0.03], rng, elevation_deg=(50, 80))
    return simulate_demonstration(name, X_WO, view, distractors, tracker=tracker)
