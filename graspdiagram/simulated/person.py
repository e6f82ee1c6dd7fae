"""The simulated person of an imitation session: speaks requests, shows an object to the robot,
pinches it with the hand model where the wrist camera sees it, and tidies the table.

The person is part of the world, not of the robot's diagram: it acts on the simulated world's
state (the station's plant context: where the hand and the objects are) between simulation
steps, and speaks into the diagram's Inbox, as a real person would move things and talk.

- Teaching: the object is put down alone near the workspace centre (the others are set aside on
  the table's far side, out of every view); once the robot waits for the grasp, the hand pinches
  the object: the pinch comes from the object's card (its reference grasp), or, for any other
  model, from the object's points above the table seen in the wrist camera's depth image.
- Tidying: a seeded layout of some objects in the workspace (touching or laid on one another
  with a given probability), the rest set aside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Role
from pydrake.math import RigidTransform, RollPitchYaw

from graspdiagram.errors import GraspDiagramError, PerceptionError
from graspdiagram.geometry import inverse, transform_points
from graspdiagram.scenario import Workspace
from graspdiagram.simulated.hand import (
    HandPose,
    PinchConfig,
    PinchTarget,
    default_poser,
    hand_keypoints_W,
    pinch_target_for_object,
    pinch_target_from_points,
    set_hand_pose,
)
from graspdiagram.simulated.scenes import Placer, place_objects
from graspdiagram.simulated.voice import PersonVoice
from graspdiagram.station import ports
from graspdiagram.station.objects import object_info
from graspdiagram.values import CameraIntrinsics

AWAY_X_WH = RigidTransform([0.0, 3.0, 1.0])  # where the hand waits: far from every camera
BOX_MARGIN_M = 0.005  # depth points this close outside an object's bounding box are its own
PINCH_LOWER = (0.0, 0.3, 0.5, 0.7)  # a pinch near the top, or this fraction of the height further down
SIDES = 8  # the directions round the object the person may reach from


@dataclass(frozen=True)
class PersonConfig:
    stands_at: tuple[float, float, float] = (1.2, 0.0, 0.6)  # the hand comes from here (W)
    pinch: PinchConfig = field(default_factory=PinchConfig)
    teach_xy_jitter: float = 0.03  # m around the workspace centre where a taught object is put
    # Where objects wait: lanes along y on the table's far side between these x, out of the
    # arm's views (they reach x = 0.72 m); harness/scenarios.py's roomy table holds them.
    aside_x_from: float = 0.75
    aside_x_to: float = 1.24
    aside_y: tuple[float, float] = (-0.85, 0.85)
    aside_gap: float = 0.015  # m between the footprints of objects set aside
    touch_probability: float = 0.35  # a tidied object pushed against an earlier one ...
    # ... and left this far from it (m): side by side with the room a finger needs (pressed
    # together, neither can be grasped from above across that side; see docs/results)
    push_gap: tuple[float, float] = (0.012, 0.025)
    stack_probability: float = 0.15  # laid on an earlier one (it settles in simulation)


@dataclass(frozen=True)
class Layout:
    """Where the tidied objects lie (instance -> X_WO) and which ones lie on another."""

    poses: dict[str, RigidTransform]
    stacked: tuple[str, ...] = ()  # resting on another object


def aside_poses(models: dict[str, str], config: PersonConfig | None = None) -> dict[str, RigidTransform]:
    """Where objects wait, out of the arm's views (also where a session's objects start):
    instance -> model, packed by their footprints along lanes (rows along y) on the table's far
    side, each lane as far from the last as their widest footprints need."""
    cfg = config or PersonConfig()
    lanes: list[list[tuple[str, float, float]]] = [[]]  # (name, radius, y)
    y = cfg.aside_y[0]
    for name in sorted(models):
        radius = object_info(models[name]).card.footprint_radius
        if y + 2 * radius > cfg.aside_y[1]:
            lanes.append([])
            y = cfg.aside_y[0]
        lanes[-1].append((name, radius, y + radius))
        y += 2 * radius + cfg.aside_gap
    poses: dict[str, RigidTransform] = {}
    x, last_radius = cfg.aside_x_from, 0.0
    for lane in lanes:
        widest = max(r for _, r, _ in lane)
        x += last_radius + widest + (cfg.aside_gap if poses else 0.0)
        if x + widest > cfg.aside_x_to:
            raise GraspDiagramError(f"no room to set {len(models)} objects aside on the table",
                                    "use fewer objects, or a scenario with a larger table")
        for name, _, y_name in lane:
            poses[name] = RigidTransform([x, y_name, 0.002])
        last_radius = widest
    return poses


class SimulatedPerson:
    """Acts on `station` (a SimStation with the hand as kinematic model `hand_instance`)."""

    def __init__(self, station, hand_instance: str, workspace: Workspace, voice: PersonVoice,
                 config: PersonConfig | None = None):
        self.station = station
        self.voice = voice
        self.plant = station.plant
        self.hand = station.kinematic[hand_instance]
        self.workspace = workspace
        self.config = config or PersonConfig()
        self.models = dict(station.object_models)
        self._order = list(self.models)
        self._placer = Placer([self.models[n] for n in self._order])  # signed-distance placement

    # -- speaking --------------------------------------------------------------------------
    def card_name(self, instance: str) -> str:
        return object_info(self.models[instance]).name

    def spoken_name(self, instance: str) -> str:
        """What the person calls the object (e.g. "blue marker" for marker_blue)."""
        return self.voice.name(self.card_name(instance))

    def request(self, intent: str, instance: str, attempt: int = 0):
        """The words of "learn X" / "pick up X" (attempt k: the k-th way of saying it)."""
        return self.voice.request(intent, self.card_name(instance), attempt)

    def answer(self, question, instance: str, turn: int = 1, meant: str | None = None):
        """The answer to the robot's question about a request for `instance` (turn k: its k-th
        question): "yes" when the robot's reading sounds like the name (a pick: names `meant`,
        the object's stored name), else the name again, alone and slowly."""
        return self.voice.answer(question, self.card_name(instance), turn, meant)

    # -- the hand ---------------------------------------------------------------------------
    def withdraw_hand(self, station_context) -> None:
        plant_context = self.station.GetMutableSubsystemContext(self.plant, station_context)
        self._set_hand(plant_context, HandPose(AWAY_X_WH.GetAsMatrix4()))

    def pinch(self, station_context, instance: str,
              intrinsics: CameraIntrinsics | None = None) -> tuple[HandPose, PinchTarget]:
        """Poses the hand pinching `instance` where it lies now; returns the pose and the pinch.
        The hand comes from where the person stands; where the wrist camera would not see the
        whole hand from there, the person reaches round from another side (as a person would,
        to show the grasp)."""
        X_WO = self.station.object_pose(station_context, instance)
        model = self.models[instance]
        centre = X_WO.translation()
        stands = np.asarray(self.config.stands_at, float)
        plant_context = self.station.GetMutableSubsystemContext(self.plant, station_context)
        points = None if object_info(model).card.reference_grasp is not None else \
            self._seen_points(station_context, instance, intrinsics)
        first = None
        # near the top first; on a model without a card, lower down a tall one's side
        heights = (0.0,) if points is None else PINCH_LOWER
        bottom = None if points is None else self._bottom_z(station_context, instance)
        for lower in heights:
            for side in range(SIDES):  # the side the person stands at, then round the object
                turn = RollPitchYaw(0, 0, side * 2 * math.pi / SIDES).ToRotationMatrix().matrix()
                tilt = centre + turn @ (stands - centre)
                if points is None:
                    target = pinch_target_for_object(model, X_WO, tilt_toward=tilt, config=self.config.pinch)
                else:
                    target = pinch_target_from_points(points, tilt_toward=tilt, config=self.config.pinch, lower=lower,
                                                      bottom_z=bottom)
                pose = default_poser().pose_for(target)
                self._set_hand(plant_context, pose)
                first = first or (pose, target)
                if intrinsics is None or self.hand_in_view(station_context, intrinsics):
                    return pose, target
        self._set_hand(plant_context, first[0])
        return first

    def hand_in_view(self, station_context, intrinsics: CameraIntrinsics) -> bool:
        """Whether every key point of the hand is inside the wrist camera's image (a margin in)."""
        plant_context = self.station.GetSubsystemContext(self.plant, station_context)
        X_WC = self.station.GetOutputPort(ports.CAMERA_POSE).Eval(station_context).GetAsMatrix4()
        points_C = transform_points(inverse(X_WC), hand_keypoints_W(self.plant, plant_context, self.hand))
        if (points_C[:, 2] <= 0).any():
            return False
        uv = intrinsics.project(points_C)
        margin = 8
        return bool(((uv[:, 0] >= margin) & (uv[:, 0] < intrinsics.width - margin)
                     & (uv[:, 1] >= margin) & (uv[:, 1] < intrinsics.height - margin)).all())

    def _set_hand(self, plant_context, pose: HandPose) -> None:
        set_hand_pose(self.plant, plant_context, self.hand, pose)
        self.plant.SetVelocities(plant_context, self.hand, np.zeros(self.plant.num_velocities(self.hand)))

    def _seen_points(self, station_context, instance: str, intrinsics: CameraIntrinsics | None) -> np.ndarray:
        """The object's surface points the wrist camera sees (its depth image) where the person
        looks: those inside the object's true bounding boxes (a person sees which object is
        which), so neither the table, another object nor the robot's own fingers count, however
        near the camera the object's top comes (a tall bottle)."""
        if intrinsics is None:
            raise PerceptionError("the simulated person cannot plan a pinch without the wrist camera",
                                  "give the scenario a wrist camera")
        depth = self.station.GetOutputPort(ports.DEPTH_IMAGE).Eval(station_context).data[:, :, 0]
        X_WC = self.station.GetOutputPort(ports.CAMERA_POSE).Eval(station_context).GetAsMatrix4()
        v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
        points_W = transform_points(X_WC, intrinsics.backproject(u, v, depth[v, u]))
        inside = np.zeros(len(points_W), bool)
        for X_WBox, half in self._object_boxes_W(station_context, instance):
            local = transform_points(inverse(X_WBox), points_W)
            inside |= (np.abs(local) <= half + BOX_MARGIN_M).all(axis=1)
        return points_W[inside & (points_W[:, 2] > 0.004)]

    def _bottom_z(self, station_context, instance: str) -> float:
        """The object's lowest point (its bounding boxes' lowest corner)."""
        corners = [X[:3, :3] @ ((2 * np.array(signs) - 1) * half) + X[:3, 3]
                   for X, half in self._object_boxes_W(station_context, instance)
                   for signs in np.ndindex(2, 2, 2)]
        return float(min(c[2] for c in corners)) if corners else 0.0

    def _object_boxes_W(self, station_context, instance: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """(X_W_box, half widths) of each of the object's geometries' oriented bounding boxes."""
        plant, inspector = self.plant, self.station.scene_graph.model_inspector()
        plant_context = self.station.GetSubsystemContext(plant, station_context)
        boxes = []
        for index in plant.GetBodyIndices(self.station.objects[instance]):
            body = plant.get_body(index)
            X_WB = plant.EvalBodyPoseInWorld(plant_context, body).GetAsMatrix4()
            for geometry in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(index), Role.kIllustration):
                obb = inspector.GetObbInGeometryFrame(geometry)
                if obb is None:
                    continue
                X_BG = inspector.GetPoseInFrame(geometry).GetAsMatrix4()
                boxes.append((X_WB @ X_BG @ obb.pose().GetAsMatrix4(), np.asarray(obb.half_width())))
        return boxes

    # -- the objects --------------------------------------------------------------------------
    def set_aside_poses(self, instances) -> dict[str, RigidTransform]:
        """Each of `instances` in its own slot of the aside lanes (the slots of all the
        person's objects, so that objects set aside at different times never meet)."""
        slots = aside_poses(self.models, self.config)
        return {name: slots[name] for name in instances}

    def teach_layout(self, instance: str, rng: np.random.Generator) -> Layout:
        """`instance` alone near the workspace centre, the others set aside."""
        ws, j = self.workspace, self.config.teach_xy_jitter
        x = 0.5 * (ws.x[0] + ws.x[1]) + rng.uniform(-j, j)
        y = 0.5 * (ws.y[0] + ws.y[1]) + rng.uniform(-j, j)
        yaw = rng.uniform(-math.pi, math.pi)
        poses = self.set_aside_poses([n for n in self.models if n != instance])
        poses[instance] = RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, 0.002])
        return Layout(poses)

    def clutter_layout(self, instances, rng: np.random.Generator) -> Layout:
        """`instances` in the workspace in the given order, each pushed against an earlier one
        until they touch, laid onto one, or set down apart (signed-distance placement: nothing
        interpenetrates); an object that finds no room and the others are set aside."""
        cfg, ws = self.config, self.workspace
        self._placer.park_all()
        indices = [self._order.index(name) for name in instances]
        placed = place_objects(self._placer, indices, rng, (ws.x[0], ws.x[1], ws.y[0], ws.y[1]),
                               cfg.touch_probability, cfg.stack_probability, cfg.push_gap)
        poses = {self._order[i]: self._placer.pose(i) for i in placed}
        stacked = tuple(n for n, X in poses.items() if X.translation()[2] > 0.005)
        poses.update(self.set_aside_poses([n for n in self.models if n not in poses]))
        return Layout(poses, stacked)

    def apply(self, station_context, layout: Layout) -> None:
        """Puts the objects where the layout says, at rest (they settle in simulation)."""
        for name, X_WO in layout.poses.items():
            self.station.set_object_pose(station_context, name, X_WO)

