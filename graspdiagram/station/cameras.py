"""The scenario's cameras in a diagram: each CameraConfig applied with Drake's ApplyCameraConfig.

ApplyCameraConfig adds an RgbdSensor that renders whenever its images are evaluated; a real
camera delivers frames at its rate, so each image is sampled at the config's fps (offset by its
capture_offset) and held in between, which is also what keeps rendering cheap. A config with an
output_delay gets Drake's RgbdSensorAsync, which samples by itself. No LCM images are published
(the diagram reads the ports).
"""

from dataclasses import dataclass

from pydrake.common.value import AbstractValue
from pydrake.geometry import SceneGraph
from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import ZeroOrderHold
from pydrake.systems.sensors import (
    ApplyCameraConfig,
    CameraConfig,
    ImageDepth32F,
    ImageLabel16I,
    ImageRgba8U,
)

from graspdiagram.values import CameraIntrinsics

NO_LCM_URL = "memq://null"  # Drake adds no publishers for this bus


@dataclass
class CameraPorts:
    color: OutputPort
    depth: OutputPort
    label: OutputPort | None  # only where config.label


def sensor_name(config: CameraConfig) -> str:
    """The name ApplyCameraConfig gives the camera's sensor system."""
    return f"rgbd_sensor_{config.name}"


def camera_intrinsics(config: CameraConfig) -> CameraIntrinsics:
    color, _ = config.MakeCameras()
    info = color.core().intrinsics()
    return CameraIntrinsics(
        info.width(), info.height(), info.focal_x(), info.focal_y(), info.center_x(), info.center_y()
    )


def _hold(builder: DiagramBuilder, port: OutputPort, model, config: CameraConfig, what: str) -> OutputPort:
    hold = builder.AddNamedSystem(
        f"{config.name}_{what}_hold",
        ZeroOrderHold(1.0 / config.fps, AbstractValue.Make(model), offset_sec=config.capture_offset),
    )
    builder.Connect(port, hold.get_input_port())
    return hold.get_output_port()


def add_camera(
    builder: DiagramBuilder,
    config: CameraConfig,
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    sampled: bool = True,
) -> CameraPorts:
    """Applies one camera config (X_PB relative to the plant frame named in X_PB.base_frame,
    the world if none) and returns its image ports.

    sampled=True delivers images at config.fps and holds them in between (what a camera does);
    sampled=False renders whenever the ports are evaluated (still images).
    """
    ApplyCameraConfig(config=config, builder=builder, plant=plant, scene_graph=scene_graph, lcm=DrakeLcm(NO_LCM_URL))
    sensor = builder.GetSubsystemByName(sensor_name(config))
    color = sensor.GetOutputPort("color_image")
    depth = sensor.GetOutputPort("depth_image_32f")
    label = sensor.GetOutputPort("label_image") if config.label else None
    if not sampled or config.output_delay > 0:  # RgbdSensorAsync samples by itself
        return CameraPorts(color, depth, label)
    w, h = config.width, config.height
    return CameraPorts(
        _hold(builder, color, ImageRgba8U(w, h), config, "color"),
        _hold(builder, depth, ImageDepth32F(w, h), config, "depth"),
        _hold(builder, label, ImageLabel16I(w, h), config, "label") if label is not None else None,
    )
