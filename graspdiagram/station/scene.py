"""The tabletop world shared by the stations and by perception tests: table, objects, cameras.

World frame W: origin on the table top at the robot's base, +X away from the robot, +Z up, so a
point's z is its height above the table.
"""


from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from pydrake.geometry import (
    Box,
    MakeRenderEngineVtk,
    ProximityProperties,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.geometry import AddContactMaterial
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
    MultibodyPlant,
)
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig, RgbdSensor, RgbdSensorDiscrete

from graspdiagram.perception.types import CameraIntrinsics
from graspdiagram.station.objects import object_model_path

RENDERER = "vtk"


@dataclass
class TableConfig:
    """A box table whose top is the plane z = 0."""

    size: list[float] = field(default_factory=lambda: [1.4, 1.2, 0.05])
    center_xy: list[float] = field(default_factory=lambda: [0.4, 0.0])
    rgba: list[float] = field(default_factory=lambda: [0.62, 0.55, 0.47, 1.0])
    friction: float = 0.8


def add_table(plant: MultibodyPlant, config: TableConfig = TableConfig()):
    """Welds the table to the world; returns its body."""
    instance = plant.AddModelInstance("table")
    body = plant.AddRigidBody("table", instance)
    sx, sy, sz = config.size
    X_WT = RigidTransform([config.center_xy[0], config.center_xy[1], -sz / 2])
    plant.WeldFrames(plant.world_frame(), body.body_frame(), X_WT)
    shape = Box(sx, sy, sz)
    props = ProximityProperties()
    AddContactMaterial(
        dissipation=3.0, friction=CoulombFriction(config.friction, config.friction), properties=props
    )
    # No hydroelastic properties: objects rest on point contacts, three times cheaper than
    # patches here and just as steady; the soft finger pads still grasp on patches.
    plant.RegisterCollisionGeometry(body, RigidTransform(), shape, "table_collision", props)
    plant.RegisterVisualGeometry(body, RigidTransform(), shape, "table_visual", np.asarray(config.rgba, float))
    return body


def add_object(
    plant: MultibodyPlant, name_or_path: str | Path, instance_name: str | None = None
) -> ModelInstanceIndex:
    """Adds one free object (shipped name or model path); returns its model instance.

    The instance is named `instance_name` (default: the model's own name, made unique).
    """
    path = object_model_path(name_or_path)
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    (instance,) = parser.AddModels(str(path))
    if instance_name and plant.GetModelInstanceName(instance) != instance_name:
        plant.RenameModelInstance(instance, instance_name)
    return instance


def object_body(plant: MultibodyPlant, instance: ModelInstanceIndex):
    """The (first) body of an object instance: the one whose pose is the object's pose."""
    return plant.get_body(plant.GetBodyIndices(instance)[0])


def add_renderer(scene_graph: SceneGraph, background: Sequence[float] = (0.8, 0.9, 1.0)) -> str:
    """A headless VTK renderer (the only one that runs without a display here)."""
    if not scene_graph.HasRenderer(RENDERER):
        params = RenderEngineVtkParams()
        params.default_clear_color = list(background[:3])
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(params))
    return RENDERER


def camera_intrinsics(config: CameraConfig) -> CameraIntrinsics:
    color, _ = config.MakeCameras()
    info = color.core().intrinsics()
    return CameraIntrinsics(
        info.width(), info.height(), info.focal_x(), info.focal_y(), info.center_x(), info.center_y()
    )


def add_rgbd_camera(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    parent_frame_id,
    X_PC: RigidTransform,
    config: CameraConfig,
    sampled: bool = True,
):
    """An RGB-D(-label) camera rigidly attached to a geometry frame.

    sampled=True renders at config.fps and holds the images in between (what a real camera
    does, and far cheaper in simulation); sampled=False renders whenever the outputs are
    evaluated (for still images).
    """
    config.renderer_name = add_renderer(scene_graph, (config.background.r(), config.background.g(), config.background.b()))
    color, depth = config.MakeCameras()
    sensor = RgbdSensor(parent_frame_id, X_PC, color, depth)
    if sampled:
        sensor = RgbdSensorDiscrete(sensor, 1.0 / config.fps, render_label_image=config.label)
    builder.AddSystem(sensor)
    sensor.set_name(f"camera_{config.name}")
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


@dataclass
class TabletopImages:
    color: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres (inf where nothing)
    label: np.ndarray  # (H, W) int32 render labels
    intrinsics: CameraIntrinsics
    X_WC: RigidTransform
    labels: dict[str, int]  # object instance name -> label value in `label`


def default_still_camera(width: int = 640, height: int = 480, fov_y_deg: float = 45.0) -> CameraConfig:
    config = CameraConfig()
    config.width, config.height = width, height
    config.focal = CameraConfig.FovDegrees(y=fov_y_deg)
    config.z_near, config.z_far = 0.05, 3.0
    config.depth, config.label = True, True
    config.name = "still"
    return config


def render_tabletop(
    objects: Sequence[tuple[str | Path, RigidTransform]],
    X_WC: RigidTransform,
    camera: CameraConfig | None = None,
    table: TableConfig | None = TableConfig(),
    add_extra: Callable[[MultibodyPlant], None] | None = None,
    set_extra: Callable[[MultibodyPlant, object], None] | None = None,
) -> TabletopImages:
    """Renders a still scene: objects (name or path, pose of O in W) on the table.

    add_extra(plant) may add more models before finalizing (a hand, say); set_extra(plant,
    plant_context) may then pose them. Objects are placed as given (no physics).
    """
    camera = camera or default_still_camera()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    if table is not None:
        add_table(plant, table)
    instances = [add_object(plant, name) for name, _ in objects]
    if add_extra is not None:
        add_extra(plant)
    plant.Finalize()
    sensor = add_rgbd_camera(
        builder, scene_graph, scene_graph.world_frame_id(), X_WC, camera, sampled=False
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    labels = {}
    for instance, (_, X_WO) in zip(instances, objects):
        body = object_body(plant, instance)
        plant.SetFreeBodyPose(plant_context, body, X_WO)
        labels[plant.GetModelInstanceName(instance)] = int(body.index())
    if set_extra is not None:
        set_extra(plant, plant_context)
    sensor_context = sensor.GetMyContextFromRoot(context)
    color = sensor.color_image_output_port().Eval(sensor_context).data[:, :, :3].copy()
    depth = sensor.depth_image_32F_output_port().Eval(sensor_context).data[:, :, 0].copy()
    label = sensor.label_image_output_port().Eval(sensor_context).data[:, :, 0].astype(np.int32)
    return TabletopImages(color, depth, label, camera_intrinsics(camera), X_WC, labels)


def look_at(eye: Sequence[float], target: Sequence[float], up: Sequence[float] = (0, 0, 1)) -> RigidTransform:
    """Camera pose X_WC at `eye` with +Z_C toward `target` and image 'up' near `up`."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:  # looking straight along `up`: pick any image x axis
        x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    from pydrake.math import RotationMatrix

    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), eye)
