"""The tabletop world shared by the stations and by perception tests: table, objects, cameras.

World frame W: origin on the table top at the robot's base, +X away from the robot, +Z up, so a
point's z is its height above the table.
"""


import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from pydrake.common.schema import Transform
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
    MultibodyPlant,
)
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig

from graspdiagram.errors import ScenarioError
from graspdiagram.scenario import RENDERER_CLASS, RENDERER_NAME, TableConfig
from graspdiagram.station.cameras import add_camera, camera_intrinsics
from graspdiagram.station.objects import object_model_path
from graspdiagram.values import CameraIntrinsics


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


def add_kinematic_model(plant: MultibodyPlant, path: str | Path, instance_name: str) -> ModelInstanceIndex:
    """Adds a model whose bodies feel no gravity and touch nothing (it must carry no collision
    geometry): it stays where its state puts it, to be seen, e.g. a simulated person's hand."""
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    (instance,) = parser.AddModels(str(path))
    if plant.GetModelInstanceName(instance) != instance_name:
        plant.RenameModelInstance(instance, instance_name)
    for body in plant.GetBodyIndices(instance):
        if plant.GetCollisionGeometriesForBody(plant.get_body(body)):
            raise ScenarioError(f"{path}: a kinematic model must carry no collision geometry",
                                "remove its <collision> elements (it is only to be seen)")
    plant.set_gravity_enabled(instance, False)
    return instance


def object_body(plant: MultibodyPlant, instance: ModelInstanceIndex):
    """The (first) body of an object instance: the one whose pose is the object's pose."""
    return plant.get_body(plant.GetBodyIndices(instance)[0])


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
    config.renderer_name, config.renderer_class = RENDERER_NAME, RENDERER_CLASS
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
    camera = copy.copy(camera)
    camera.X_PB = Transform(X_WC)  # no base frame: in the world
    camera.label = True
    images = add_camera(builder, camera, plant, scene_graph, sampled=False)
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
    color = images.color.Eval(images.color.get_system().GetMyContextFromRoot(context)).data[:, :, :3].copy()
    depth = images.depth.Eval(images.depth.get_system().GetMyContextFromRoot(context)).data[:, :, 0].copy()
    label = images.label.Eval(images.label.get_system().GetMyContextFromRoot(context)).data[:, :, 0].astype(np.int32)
    return TabletopImages(color, depth, label, camera_intrinsics(camera), X_WC, labels)
