"""hwsim's cameras: each simulated camera's sampled images out as lcmt_image_array (Drake's
ImageToLcmImageArrayT) at the camera's rate, on the station's channel for it: colour RGBA8 and
depth as 16-bit millimetres, as a RealSense sends it, zlib-compressed: LcmImageArrayToImages in
pydrake 1.51.1 decodes an uncompressed depth image short (it copies width x height bytes, so
the last half of a 16-bit image, or three quarters of a float one, stay zero). Frames are
rendered once each, by the station's sample-and-hold."""

from __future__ import annotations

from drake import lcmt_image_array
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.sensors import ImageDepth16U, ImageDepth32F

from graspdiagram.hwsim.joint_station import JointStation
from graspdiagram.scenario import WRIST_CAMERA, camera_named
from graspdiagram.station import ports
from graspdiagram.station.hardware.bus import Channels, add_publisher
from graspdiagram.station.hardware.camera import add_image_array_encoder


class DepthToMillimetres(LeafSystem):
    """ImageDepth32F (m; inf too far, 0 too close) -> ImageDepth16U (mm; 65535 too far, 0 too close)."""

    def __init__(self, width: int, height: int):
        super().__init__()
        self._depth = self.DeclareAbstractInputPort("depth_32f", AbstractValue.Make(ImageDepth32F(width, height)))
        self.DeclareAbstractOutputPort("depth_16u", lambda: AbstractValue.Make(ImageDepth16U(width, height)), self._calc)

    def _calc(self, context, output):
        depth = self._depth.Eval(context)
        image = output.get_mutable_value()
        if (image.width(), image.height()) != (depth.width(), depth.height()):
            image.resize(depth.width(), depth.height())
        mm = np.nan_to_num(depth.data * 1000.0, nan=0.0, posinf=65535.0)
        image.mutable_data[:] = np.clip(np.rint(mm), 0, 65535).astype(np.uint16)


def add_camera_publishers(builder: DiagramBuilder, lcm, station: JointStation, channels: Channels) -> None:
    for name in station.scenario.cameras:
        config = camera_named(station.scenario, name)
        prefix = "" if name == WRIST_CAMERA else f"{name}_"
        encoder, color, depth = add_image_array_encoder(builder, f"{name}_image_array")
        millimetres = builder.AddNamedSystem(f"{name}_depth_16u", DepthToMillimetres(config.width, config.height))
        builder.Connect(station.GetOutputPort(prefix + ports.COLOR_IMAGE), color)
        builder.Connect(station.GetOutputPort(prefix + ports.DEPTH_IMAGE), millimetres.get_input_port())
        builder.Connect(millimetres.get_output_port(), depth)
        publisher = add_publisher(builder, f"{name}_image_publisher", channels.camera(name), lcmt_image_array, lcm,
                                  1.0 / config.fps, cpp=True, offset=config.capture_offset + config.output_delay)
        builder.Connect(encoder.image_array_t_msg_output_port(), publisher.get_input_port())
