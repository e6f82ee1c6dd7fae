"""Rendered cluttered tabletop scenes with ground-truth labels, for testing segmenters.

Every scene comes from a seed: which objects, their yaw, whether each is pushed against an
earlier one (touching), laid onto one (overlapping), or set down apart, the table's colour, and
the camera's viewpoint. Placement uses Drake's signed-distance queries on the objects'
collision geometry, so touching objects really touch and nothing interpenetrates; no physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pybullet_data
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.data.model_prep import prepare_model
from graspdiagram.geometry import look_at
from graspdiagram.scenario import TableConfig
from graspdiagram.station.scene import (
    add_object,
    add_table,
    default_still_camera,
    object_body,
    render_tabletop,
)
from graspdiagram.values import CameraIntrinsics


@dataclass
class ClutterConfig:
    min_objects: int = 4
    max_objects: int = 8
    touch_probability: float = 0.45  # pushed against an earlier object until they touch
    stack_probability: float = 0.15  # laid onto an earlier object
    region: tuple[float, float, float, float] = (0.3, 0.65, -0.2, 0.2)  # x0, x1, y0, y1 in W
    camera_distance: tuple[float, float] = (0.5, 0.8)
    camera_elevation_deg: tuple[float, float] = (45.0, 85.0)
    width: int = 640
    height: int = 480
    fov_y_deg: float = 45.0
    randomize_table_colour: bool = True


@dataclass
class ClutterScene:
    seed: int
    objects: list[tuple[str, object]]  # (shipped name or model path, X_WO RigidTransform)
    X_WC: object  # RigidTransform
    table_rgba: list[float] = field(default_factory=list)


@dataclass
class RenderedScene:
    scene: ClutterScene
    color: np.ndarray
    depth: np.ndarray
    label: np.ndarray
    intrinsics: CameraIntrinsics
    object_labels: dict[str, int]  # instance name -> label value

    def object_masks(self, min_pixels: int = 1) -> dict[str, np.ndarray]:
        """Ground-truth visible mask of each object with at least min_pixels in view."""
        out = {}
        for name, value in self.object_labels.items():
            mask = self.label == value
            if mask.sum() >= min_pixels:
                out[name] = mask
        return out


def random_urdf_paths(indices: Sequence[int]) -> list[str]:
    """pybullet_data's random_urdfs objects (an external evaluation set: never tune on it).

    Their OBJ meshes have no normals, which Drake's renderer refuses: pass
    `prepare=renderable_random_urdf` to generate_clutter_scene to copy the chosen ones.
    """
    root = Path(pybullet_data.getDataPath()) / "random_urdfs"
    return [str(root / f"{i:03d}" / f"{i:03d}.urdf") for i in indices]


def renderable_random_urdf(path: str) -> str:
    """A copy of a random_urdfs model that Drake can render and simulate, in the user's cache
    folder (graspdiagram.data.model_prep): its OBJ with normals, and its inertia, where not
    physical (pybullet's random_urdfs all say ixx = iyy = 1, izz = 0 kg m^2 for 0.1 kg), that of
    a solid box of its mesh's size."""
    return str(prepare_model(path).path)


def generate_clutter_scene(
    seed: int, candidates: Sequence[str], config: ClutterConfig | None = None, prepare=None
) -> ClutterScene:
    """Chooses objects from `candidates` (names or model paths) and places them by `seed`.

    `prepare` maps each chosen candidate to the model actually loaded (e.g. a converted copy).
    """
    cfg = config or ClutterConfig()
    rng = np.random.default_rng(seed)
    n = int(rng.integers(cfg.min_objects, cfg.max_objects + 1))
    n = min(n, len(candidates))
    chosen = [candidates[i] for i in rng.choice(len(candidates), n, replace=False)]
    if prepare is not None:
        chosen = [prepare(c) for c in chosen]
    placer = Placer(chosen)
    placed = place_objects(placer, range(n), rng, cfg.region, cfg.touch_probability, cfg.stack_probability)
    objects = [(chosen[i], placer.pose(i)) for i in placed]
    centre = np.mean([X.translation()[:2] for _, X in objects], axis=0)
    distance = rng.uniform(*cfg.camera_distance)
    elevation = math.radians(rng.uniform(*cfg.camera_elevation_deg))
    azimuth = rng.uniform(-math.pi, math.pi)
    target = np.array([centre[0], centre[1], 0.02])
    eye = target + distance * np.array(
        [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
         math.sin(elevation)]
    )
    X_WC = look_at(eye, target)
    table_rgba = [0.62, 0.55, 0.47, 1.0]
    if cfg.randomize_table_colour:
        # wood, grey or pale laminate: a plausible table, never a saturated colour
        base = rng.choice([[0.62, 0.55, 0.47], [0.5, 0.5, 0.52], [0.85, 0.84, 0.8], [0.45, 0.33, 0.22]])
        table_rgba = list(np.clip(np.asarray(base) + rng.normal(0, 0.03, 3), 0, 1)) + [1.0]
    return ClutterScene(seed=seed, objects=objects, X_WC=X_WC, table_rgba=table_rgba)


def place_objects(placer: "Placer", indices: Sequence[int], rng: np.random.Generator,
                  region: tuple[float, float, float, float], touch_probability: float,
                  stack_probability: float, push_gap: tuple[float, float] = (0.0, 0.0)) -> list[int]:
    """Places the placer's objects `indices` in turn: each pushed against an earlier one until
    they touch (then back by a gap drawn from `push_gap`), laid onto one, or set down apart in
    `region` (x0, x1, y0, y1), by `rng`. Returns the indices placed (an object that finds no
    room stays parked)."""
    x0, x1, y0, y1 = region
    placed: list[int] = []
    for i in indices:
        yaw = rng.uniform(-math.pi, math.pi)
        mode = rng.uniform()
        ok = False
        if placed and mode < touch_probability:
            j, heading = placed[int(rng.integers(len(placed)))], rng.uniform(-math.pi, math.pi)
            gap = rng.uniform(*push_gap) if push_gap[1] > 0 else 0.0
            ok = placer.push_against(i, j, yaw, heading, placed, gap)
        elif placed and mode < touch_probability + stack_probability:
            j = placed[int(rng.integers(len(placed)))]
            offset = rng.normal(0.0, 0.02, 2)
            ok = placer.lay_onto(i, j, yaw, offset, placed)
        if not ok:
            for _ in range(40):
                xy = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
                if placer.set_down(i, xy, yaw, placed):
                    ok = True
                    break
        if ok:
            placed.append(i)
    return placed


def touching_scene(names: Sequence[str], seed: int = 0, camera_distance: float = 0.55,
                   elevation_deg: float = 65.0) -> ClutterScene:
    """The first object in the middle of the table, each next one pushed against the previous
    one until they touch (a known hard case: one piece in depth, two objects)."""
    rng = np.random.default_rng(seed)
    placer = Placer(list(names))
    placer.set_down(0, np.array([0.5, 0.0]), rng.uniform(-math.pi, math.pi), [])
    placed = [0]
    for i in range(1, len(names)):
        if not placer.push_against(i, i - 1, rng.uniform(-math.pi, math.pi),
                                   rng.uniform(-math.pi, math.pi), placed):
            raise RuntimeError(f"could not push {names[i]} against {names[i - 1]}")
        placed.append(i)
    objects = [(names[i], placer.pose(i)) for i in placed]
    centre = np.mean([X.translation()[:2] for _, X in objects], axis=0)
    az = rng.uniform(-math.pi, math.pi)
    el = math.radians(elevation_deg)
    target = np.array([centre[0], centre[1], 0.02])
    eye = target + camera_distance * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return ClutterScene(seed=seed, objects=objects, X_WC=look_at(eye, target))


def render_scene(scene: ClutterScene, config: ClutterConfig | None = None, add_extra=None,
                 set_extra=None) -> RenderedScene:
    cfg = config or ClutterConfig()
    camera = default_still_camera(cfg.width, cfg.height, cfg.fov_y_deg)
    table = TableConfig(rgba=list(scene.table_rgba)) if scene.table_rgba else TableConfig()
    images = render_tabletop(scene.objects, scene.X_WC, camera=camera, table=table,
                             add_extra=add_extra, set_extra=set_extra)
    return RenderedScene(scene, images.color, images.depth, images.label, images.intrinsics,
                         images.labels)


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


def best_iou_per_object(gt_masks: dict[str, np.ndarray], predicted: Sequence[np.ndarray]) -> dict[str, float]:
    """For each ground-truth object, the IoU of the predicted mask that overlaps it best."""
    out = {}
    for name, gt in gt_masks.items():
        out[name] = max((mask_iou(gt, m) for m in predicted), default=0.0)
    return out


class Placer:
    """A plant holding the table and the chosen objects, for signed-distance placement."""

    PARK = 50.0  # objects not placed yet wait far away

    def __init__(self, models: Sequence[str]):
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        table = add_table(self.plant)
        instances = [add_object(self.plant, m) for m in models]
        self.plant.Finalize()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.sg_context = self.scene_graph.GetMyContextFromRoot(self.context)
        self.bodies = [object_body(self.plant, inst) for inst in instances]
        self.table_ids = set(self.plant.GetCollisionGeometriesForBody(table))
        self.ids = [set(self.plant.GetCollisionGeometriesForBody(b)) for b in self.bodies]
        self.park_all()

    def park_all(self) -> None:
        for i in range(len(self.bodies)):
            self._set(i, 0.0, np.array([self.PARK + i, self.PARK, 0.0]))

    def pose(self, i: int):
        return self.plant.GetFreeBodyPose(self.plant_context, self.bodies[i])

    def _set(self, i: int, yaw: float, p: np.ndarray) -> None:
        self.plant.SetFreeBodyPose(self.plant_context, self.bodies[i],
                                   RigidTransform(RollPitchYaw(0.0, 0.0, yaw), p))

    def _distances(self, i: int, others: Sequence[int]) -> tuple[float, float]:
        """(distance to the table, distance to the nearest of `others`) for object i."""
        query = self.scene_graph.get_query_output_port().Eval(self.sg_context)
        mine = self.ids[i]
        theirs = set().union(*(self.ids[j] for j in others)) if others else set()
        d_table, d_other = np.inf, np.inf
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.3):
            a, b = pair.id_A, pair.id_B
            if a in mine:
                other = b
            elif b in mine:
                other = a
            else:
                continue
            if other in self.table_ids:
                d_table = min(d_table, pair.distance)
            elif other in theirs:
                d_other = min(d_other, pair.distance)
        return d_table, d_other

    def _rest_on_table(self, i: int, yaw: float, xy: np.ndarray) -> None:
        z = 0.0
        for _ in range(3):
            self._set(i, yaw, np.array([xy[0], xy[1], z]))
            d_table, _ = self._distances(i, [])
            if not np.isfinite(d_table) or abs(d_table) < 1e-4:
                break
            z -= d_table

    def set_down(self, i: int, xy: np.ndarray, yaw: float, placed: Sequence[int], gap: float = 0.004) -> bool:
        self._rest_on_table(i, yaw, xy)
        _, d = self._distances(i, placed)
        if d >= gap:
            return True
        self._set(i, 0.0, np.array([self.PARK + i, self.PARK, 0.0]))
        return False

    def push_against(self, i: int, j: int, yaw: float, heading: float, placed: Sequence[int],
                     gap: float = 0.0) -> bool:
        """Slides object i toward object j along `heading` until it touches something, then
        back by `gap` (where that spot is free too)."""
        c = self.pose(j).translation()[:2]
        direction = np.array([math.cos(heading), math.sin(heading)])

        def free_at(s: float) -> bool:
            self._rest_on_table(i, yaw, c + s * direction)
            return self._distances(i, placed)[1] > 0.0

        good, bad = None, None
        for s in np.arange(0.35, 0.0, -0.01):
            if not free_at(s):
                bad = s
                break
            good = s
        if good is None or bad is None:
            return False
        for _ in range(12):  # bisect down to a sub-millimetre gap
            mid = 0.5 * (good + bad)
            if free_at(mid):
                good = mid
            else:
                bad = mid
        if gap > 0.0 and free_at(good + gap):
            return True
        self._rest_on_table(i, yaw, c + good * direction)
        return True

    def lay_onto(self, i: int, j: int, yaw: float, offset: np.ndarray, placed: Sequence[int]) -> bool:
        """Lowers object i onto object j (partly overlapping in the image)."""
        c = self.pose(j).translation()[:2] + offset
        self._rest_on_table(i, yaw, c)
        base_z = self.pose(i).translation()[2]
        lo, hi = 0.0, 0.3
        self._set(i, yaw, np.array([c[0], c[1], base_z + hi]))
        if self._distances(i, placed)[1] <= 0.0:
            return False
        self._set(i, yaw, np.array([c[0], c[1], base_z]))
        if self._distances(i, placed)[1] > 0.0:
            return True  # nothing underneath after all: it stands on the table
        for _ in range(14):
            mid = 0.5 * (lo + hi)
            self._set(i, yaw, np.array([c[0], c[1], base_z + mid]))
            if self._distances(i, placed)[1] > 0.0:
                hi = mid
            else:
                lo = mid
        self._set(i, yaw, np.array([c[0], c[1], base_z + hi]))
        return True
