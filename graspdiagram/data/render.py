"""Batch rendering of object model files (URDF / SDFormat / OBJ) into FSS-1000-style images.

One Drake diagram renders a batch of models: all models sit in one MultibodyPlant, spaced so
far apart that the camera's far clipping plane hides all but the one it looks at; a free
"camera body" carries one RgbdSensor per lighting rig (each rig is its own RenderEngineVtk,
since VTK lights are fixed when an engine is made). A view is then just a camera pose: set
the body pose, evaluate one sensor's colour and label images. The mask comes from the label
image; the background is composited afterwards from the mask, so backgrounds cost nothing to
vary and the mask stays exact.

The models come from model_files.discover_models (or a generator); each batch loads them from
a loadable copy of their folders (model_mirror.py) and is one job (graspdiagram.scaleout:
in-process or a Ray task); a view's random stream depends only on the seed, the class name and
the image index, never on the worker.
"""

from __future__ import annotations

import shutil
import tempfile
import time
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    ClippingRange,
    ColorRenderCamera,
    Convex,
    Cylinder,
    DepthRange,
    DepthRenderCamera,
    Ellipsoid,
    LightParameter,
    MakeRenderEngineVtk,
    Mesh,
    RenderCameraCore,
    RenderEngineVtkParams,
    RenderLabel,
    Rgba,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from graspdiagram.atomic import write_json
from graspdiagram.data.fss import complete_class_dir, write_fss_class
from graspdiagram.data.model_files import ModelSource
from graspdiagram.data.model_mirror import mirror_models
from graspdiagram.errors import ModelFileError
from graspdiagram.scaleout import Job, Pool, in_process


@dataclass
class RenderConfig:
    """How a model is photographed. Defaults are the ones the shipped data used."""

    image_size: int = 160  # square colour image, pixels
    fov_y_deg: float = 45.0
    images_per_model: int = 10
    seed: int = 0
    models_per_scene: int = 25  # models loaded into one diagram (rebuild cost amortised)
    fill_range: tuple[float, float] = (0.45, 0.85)  # bounding-sphere diameter / image height
    centre_jitter: float = 0.12  # max offset of the object centre, fraction of image size
    min_elevation_deg: float = 15.0  # camera above the object's horizon
    topple_prob: float = 0.3  # chance the object lies on another side
    jpeg_quality: int = 92
    min_mask_fraction: float = 0.015  # views whose mask covers less of the image are redrawn


@dataclass
class RenderReport:
    rendered: list[str] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)  # name -> reason
    reused: list[str] = field(default_factory=list)  # complete folders found and kept
    seconds: float = 0.0


# ----------------------------------------------------------------------------- lighting

# (direction the light travels in the camera frame (+Z forward, +Y down), RGB, intensity);
# "point" rigs put a light at the camera. Several rigs so lighting varies per image.
LIGHT_RIGS: list[list[dict]] = [
    [dict(type="directional", direction=[0.5, 0.6, 1.0], color=[1.0, 1.0, 1.0], intensity=1.0),
     dict(type="directional", direction=[-0.6, -0.2, 1.0], color=[1.0, 1.0, 1.0], intensity=0.35)],
    [dict(type="directional", direction=[-0.7, 0.4, 1.0], color=[1.0, 0.9, 0.75], intensity=1.0),
     dict(type="directional", direction=[0.5, -0.3, 1.0], color=[0.7, 0.8, 1.0], intensity=0.3)],
    [dict(type="point", direction=[0.0, 0.0, 1.0], color=[1.0, 1.0, 1.0], intensity=1.1)],
    [dict(type="directional", direction=[0.0, 1.0, 0.6], color=[0.85, 0.9, 1.0], intensity=1.1),
     dict(type="directional", direction=[0.0, -0.3, 1.0], color=[1.0, 1.0, 1.0], intensity=0.4)],
    [dict(type="directional", direction=[0.3, 0.3, 1.0], color=[1.0, 0.95, 0.9], intensity=0.65)],
]


def _vtk_params(rig: list[dict]):
    params = RenderEngineVtkParams()
    params.default_clear_color = [0.5, 0.5, 0.5]
    lights = []
    for spec in rig:
        d = np.asarray(spec["direction"], float)
        lights.append(LightParameter(
            type=spec["type"], color=Rgba(*spec["color"], 1.0), intensity=spec["intensity"],
            direction=d / np.linalg.norm(d), position=[0.0, 0.0, 0.0], frame="camera",
            attenuation_values=[1.0, 0.0, 0.0]))
    params.lights = lights
    return params


# ----------------------------------------------------------------------------- one scene


class SceneBatch:
    """A diagram holding several models and one movable camera with several light rigs."""

    def __init__(self, models: list[ModelSource], config: RenderConfig, package_root: Path | None):
        self.config = config
        self.models = models
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self.rigs = [f"rig{i}" for i in range(len(LIGHT_RIGS))]
        for name, rig in zip(self.rigs, LIGHT_RIGS):
            scene_graph.AddRenderer(name, MakeRenderEngineVtk(_vtk_params(rig)))
        parser = Parser(plant)
        parser.SetAutoRenaming(True)
        if package_root is not None:
            parser.package_map().PopulateFromFolder(str(package_root))
        self.instances = []
        for m in models:
            instances = parser.AddModels(str(m.path))
            self.instances.append(instances)
        cam_instance = plant.AddModelInstance("graspdiagram_camera")
        self.camera_body = plant.AddRigidBody(
            "camera", cam_instance, SpatialInertia(1.0, np.zeros(3), UnitInertia(1.0, 1.0, 1.0)))
        # Bounds in each model's own frame decide the spacing, then every floating body moves.
        plant.Finalize()
        self.plant = plant
        tmp_ctx = plant.CreateDefaultContext()
        inspector = scene_graph.model_inspector()
        centres, radii = [], []
        for instances in self.instances:
            pts = self._model_points(plant, tmp_ctx, inspector, instances)
            if len(pts) == 0:
                raise ModelFileError("model has no visual geometry", "add <visual> elements")
            lo, hi = pts.min(0), pts.max(0)
            c = (lo + hi) / 2
            centres.append(c)
            radii.append(max(float(np.linalg.norm(pts - c, axis=1).max()), 1e-4))
        self.radii = np.array(radii)
        fov = np.radians(config.fov_y_deg)
        d_max = self.radii.max() / np.tan(config.fill_range[0] * fov / 2)
        d_min = self.radii / np.tan(config.fill_range[1] * fov / 2)
        near = max(1e-4, 0.5 * float(np.min(d_min - self.radii)))
        far = d_max + 2.2 * self.radii.max()
        spacing = far + d_max + 3 * self.radii.max()
        self.offsets = [np.array([spacing * (i + 1), 0.0, 0.0]) for i in range(len(models))]
        self.centres_W = []
        # Floating bodies are placed by default poses; a model welded to the world in its file
        # stays where it is, which is fine as long as nothing else sits there.
        self._placements = []
        for instances, off, c in zip(self.instances, self.offsets, centres):
            floating = [b for mi in instances for b in
                        (plant.get_body(i) for i in plant.GetBodyIndices(mi))
                        if b.is_floating_base_body()]
            if floating:
                self._placements.append((floating, off))
                self.centres_W.append(c + off)
            else:
                self.centres_W.append(c)
        sensors = []
        for name in self.rigs:
            core = RenderCameraCore(
                name, CameraInfo(config.image_size, config.image_size, fov),
                ClippingRange(near, far), RigidTransform())
            sensor = builder.AddSystem(RgbdSensor(
                plant.GetBodyFrameIdOrThrow(self.camera_body.index()), RigidTransform(),
                ColorRenderCamera(core, False),
                DepthRenderCamera(core, DepthRange(near * 1.01, far * 0.99))))
            builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
            sensors.append(sensor)
        self.sensors = sensors
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        for bodies, off in self._placements:
            for b in bodies:
                X = plant.EvalBodyPoseInWorld(self.plant_context, b)
                plant.SetFloatingBaseBodyPoseInWorldFrame(
                    self.plant_context, b, RigidTransform(X.rotation(), X.translation() + off))
        self.sensor_contexts = [s.GetMyContextFromRoot(self.context) for s in sensors]

    @staticmethod
    def _model_points(plant, ctx, inspector, instances) -> np.ndarray:
        pts = []
        for mi in instances:
            for bi in plant.GetBodyIndices(mi):
                body = plant.get_body(bi)
                X_WB = plant.EvalBodyPoseInWorld(ctx, body)
                for gid in plant.GetVisualGeometriesForBody(body):
                    shape = inspector.GetShape(gid)
                    X_BG = inspector.GetPoseInFrame(gid)
                    if isinstance(shape, (Mesh, Convex)):
                        hull = shape.GetConvexHull()
                        p = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
                    elif isinstance(shape, Box):
                        h = np.array([shape.width(), shape.depth(), shape.height()]) / 2
                        p = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                      for sz in (-1, 1)]) * h
                    elif isinstance(shape, Sphere):
                        p = np.eye(3).repeat(2, 0) * np.tile([1, -1], 3)[:, None] * shape.radius()
                    elif isinstance(shape, Ellipsoid):
                        p = (np.eye(3).repeat(2, 0) * np.tile([1, -1], 3)[:, None]
                             * [shape.a(), shape.b(), shape.c()])
                    elif isinstance(shape, (Cylinder, Capsule)):
                        r = shape.radius()
                        h = shape.length() / 2 + (r if isinstance(shape, Capsule) else 0)
                        p = np.array([[sx * r, sy * r, sz * h] for sx in (-1, 1)
                                      for sy in (-1, 1) for sz in (-1, 1)])
                    else:
                        continue
                    X = X_WB.multiply(X_BG)
                    pts.append((X.rotation().matrix() @ p.T).T + X.translation())
        return np.concatenate(pts) if pts else np.zeros((0, 3))

    def camera_pose(self, i: int, rng: np.random.Generator):
        """A random view of model i: orbit, distance, roll, and which side it lies on."""
        cfg = self.config
        fov = np.radians(cfg.fov_y_deg)
        # The object "lies" on a random side: rotate the camera's orbit instead of the object.
        R_topple = np.eye(3)
        if rng.random() < cfg.topple_prob:
            axis = rng.integers(3)
            R_topple = RotationMatrix.MakeXRotation(np.pi / 2).matrix() if axis == 0 else (
                RotationMatrix.MakeYRotation(np.pi / 2).matrix() if axis == 1
                else RotationMatrix.MakeXRotation(np.pi).matrix())
        elev = np.radians(rng.uniform(cfg.min_elevation_deg, 90.0))
        azim = rng.uniform(0, 2 * np.pi)
        fill = rng.uniform(*cfg.fill_range)
        dist = self.radii[i] / np.tan(fill * fov / 2)
        view_dir = R_topple @ np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
        centre = self.centres_W[i]
        p_WC = centre + dist * view_dir
        z = -view_dir  # optical axis toward the object
        up = R_topple @ np.array([0.0, 0.0, 1.0])
        x = np.cross(up, z) if abs(np.dot(up, z)) < 0.99 else np.cross([1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        roll = rng.uniform(-np.pi, np.pi)
        c, s = np.cos(roll), np.sin(roll)
        x, y = c * x + s * y, -s * x + c * y
        # Off-centre the object a little: shift the camera sideways in its own plane.
        half = dist * np.tan(fov / 2)
        shift = rng.uniform(-cfg.centre_jitter, cfg.centre_jitter, 2) * 2 * half
        p_WC = p_WC - shift[0] * x - shift[1] * y
        R = RotationMatrix(np.column_stack([x, y, z]))
        return RigidTransform(R, p_WC)

    def render(self, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 against the clear colour, and the object mask (H, W) bool."""
        X_WC = self.camera_pose(i, rng)
        self.plant.SetFloatingBaseBodyPoseInWorldFrame(self.plant_context, self.camera_body, X_WC)
        k = int(rng.integers(len(self.sensors)))
        sensor, sctx = self.sensors[k], self.sensor_contexts[k]
        rgb = np.array(sensor.color_image_output_port().Eval(sctx).data[:, :, :3])
        label = np.array(sensor.label_image_output_port().Eval(sctx).data[:, :, 0])
        mask = (label >= 0) & (label < int(RenderLabel.kMaxUnreserved))
        return rgb, mask


# ----------------------------------------------------------------------------- image finishing


def random_background(rng: np.random.Generator, size: int) -> np.ndarray:
    """Plain, gradient, blotchy, striped, checkered or grainy backgrounds (uint8 RGB)."""
    c0, c1 = rng.uniform(0, 255, 3), rng.uniform(0, 255, 3)
    y, x = np.mgrid[0:size, 0:size] / size
    kind = rng.integers(6)
    if kind == 0:
        a = np.zeros((size, size))
    elif kind == 1:
        th = rng.uniform(0, np.pi)
        a = x * np.cos(th) + y * np.sin(th)
        a = (a - a.min()) / max(np.ptp(a), 1e-6)
    elif kind == 2:
        n = int(rng.integers(3, 10))
        a = cv2.resize(rng.random((n, n)), (size, size), interpolation=cv2.INTER_CUBIC)
        a = np.clip((a - a.min()) / max(np.ptp(a), 1e-6), 0, 1)
    elif kind == 3:
        th, n = rng.uniform(0, np.pi), rng.uniform(3, 20)
        a = (((x * np.cos(th) + y * np.sin(th)) * n) % 1.0 < 0.5).astype(float)
    elif kind == 4:
        n = rng.uniform(3, 12)
        a = ((np.floor(x * n) + np.floor(y * n)) % 2).astype(float)
    else:  # wood-ish grain
        th = rng.uniform(0, np.pi)
        t = x * np.cos(th) + y * np.sin(th)
        wobble = cv2.resize(rng.random((6, 6)), (size, size), interpolation=cv2.INTER_CUBIC)
        a = 0.5 + 0.5 * np.sin((t * rng.uniform(10, 40)) + 4 * wobble)
    img = c0 * (1 - a[..., None]) + c1 * a[..., None]
    img += rng.normal(0, rng.uniform(0, 8), img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def finish_image(rgb: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Illumination jitter on the object, a random background, sensor noise, slight blur."""
    obj = rgb.astype(np.float32) / 255.0
    gain = rng.uniform(0.8, 1.2) * (1 + rng.normal(0, 0.05, 3))
    gamma = rng.uniform(0.85, 1.2)
    obj = np.clip(obj * gain, 0, 1) ** gamma * 255.0
    bg = random_background(rng, rgb.shape[0]).astype(np.float32)
    m = mask[..., None].astype(np.float32)
    img = obj * m + bg * (1 - m)
    img += rng.normal(0, rng.uniform(0, 3), img.shape)
    img = np.clip(img, 0, 255).astype(np.uint8)
    if rng.random() < 0.2:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.4, 0.9))
    return img


def view_rng(seed: int, name: str, image_index: int) -> np.random.Generator:
    """The random stream of one image: the same for a model whatever batch it falls in."""
    return np.random.default_rng([seed, zlib.crc32(name.encode()), image_index])


# ----------------------------------------------------------------------------- driver


def render_models(models: list[ModelSource], models_root: Path, out_root: Path,
                  config: RenderConfig, progress: bool = True,
                  manifest_extra: dict | None = None, pool: Pool | None = None) -> RenderReport:
    """Renders each model into out_root/<name>/{1..N}.jpg + .png; keeps complete folders.
    Each batch of `config.models_per_scene` models is one of `pool`'s jobs (default:
    in-process); workers write their classes into out_root (a shared folder on a cluster)."""
    pool = pool or in_process()
    t0 = time.time()
    out_root = Path(out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    clear_partial(out_root)  # half-written class folders of an interrupted run start again
    report = RenderReport()
    todo = []
    for m in models:
        if complete_class_dir(out_root / m.name, config.images_per_model):
            report.reused.append(m.name)
        else:
            todo.append(m)
    step = config.models_per_scene
    batches = [todo[start:start + step] for start in range(0, len(todo), step)]
    jobs = [Job(f"batch-{b:05d}", (batch,), size=len(batch) * config.images_per_model) for b, batch in enumerate(batches)]
    for rendered, skipped in pool.map(render_batch, jobs, shared=(Path(models_root), out_root, config),
                                      desc="render", unit="img", progress=progress):
        report.rendered += rendered
        report.skipped.update(skipped)
    report.seconds = time.time() - t0
    manifest = {
        "render_config": asdict(config),
        "models_root": str(models_root),
        "classes": sorted(report.rendered + report.reused),
        "skipped": report.skipped,
        "seconds": round(report.seconds, 1),
        **pool.describe(),
        **(manifest_extra or {}),
    }
    write_json(out_root / "render_manifest.json", manifest, indent=1)
    return report


def render_batch(shared: tuple[Path, Path, RenderConfig], members: list[ModelSource]) -> tuple[list[str], dict]:
    """A job: renders `members` (one scene) into out_root from a loadable copy of their folders;
    (the classes written, {class: why skipped})."""
    models_root, out_root, config = shared
    report = RenderReport()
    with tempfile.TemporaryDirectory(prefix="graspdiagram-render-") as tmp:
        mirrored = mirror_models(models_root, members, Path(tmp) / "models")
        for scene, batch in _buildable_batches(mirrored, config, Path(tmp) / "models", report):
            for i, m in enumerate(batch):
                images = _render_one(scene, i, m.name, config)
                if images is None:
                    report.skipped[m.name] = "the object never showed a big enough mask"
                else:
                    write_fss_class(out_root / m.name, images, config.jpeg_quality)
                    report.rendered.append(m.name)
    return report.rendered, report.skipped


def _buildable_batches(chunk, config, package_root, report):
    """Builds one scene for the chunk; if that fails, one scene per model, dropping the bad."""
    try:
        yield SceneBatch(chunk, config, package_root), chunk
        return
    except Exception:  # noqa: BLE001 - find which model is at fault below
        pass
    for m in chunk:
        try:
            scene = SceneBatch([m], config, package_root)
        except Exception as err:  # noqa: BLE001 - one bad model must not stop the rest
            report.skipped[m.name] = f"{type(err).__name__}: {str(err).splitlines()[0][:300]}"
            continue
        yield scene, [m]


def _render_one(scene: SceneBatch, i: int, name: str, config: RenderConfig):
    images = []
    for n in range(config.images_per_model):
        rng = view_rng(config.seed, name, n)
        best = None
        for _attempt in range(8):  # redraw views that show too little (thin objects end-on)
            rgb, mask = scene.render(i, rng)
            if best is None or mask.sum() > best[1].sum():
                best = (rgb, mask)
            if mask.mean() >= config.min_mask_fraction:
                break
        rgb, mask = best
        if mask.sum() < 20:
            return None
        images.append((finish_image(rgb, mask, rng), mask))
    return images


def clear_partial(out_root: Path) -> None:
    """Removes half-written class folders left by an interrupted run."""
    for p in Path(out_root).glob(".partial-*"):
        shutil.rmtree(p, ignore_errors=True)
