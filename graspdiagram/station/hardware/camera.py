"""A camera over lcmt_image_array (RGB + DEPTH16, as Drake's camera publishers and the RealSense
bridge send it), decoded by Drake's LcmImageArrayToImages into the simulated camera's image
types (ImageRgba8U, ImageDepth32F, ImageLabel16I). A Python-decoded copy of each frame feeds
the watchdog's frame count. add_image_array_encoder is the sending side, for every sender
(hwsim's cameras, the RealSense bridge)."""

from __future__ import annotations

from dataclasses import dataclass

from drake import lcmt_image_array
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort
from pydrake.systems.sensors import ImageToLcmImageArrayT, LcmImageArrayToImages, PixelType

from graspdiagram.station.hardware.bus import add_subscriber
from graspdiagram.station.hardware.watchdog import FrameStream


def add_image_array_encoder(builder: DiagramBuilder, name: str) -> tuple[ImageToLcmImageArrayT, InputPort, InputPort]:
    """The sending side (hwsim's cameras, the RealSense bridge): Drake's ImageToLcmImageArrayT
    with a colour (ImageRgba8U) and a depth (ImageDepth16U, millimetres) input, zlib-compressed:
    LcmImageArrayToImages in pydrake 1.51.1 decodes an uncompressed depth image short. The
    message's header.utime is the context time. Returns (encoder, colour input, depth input)."""
    encoder = builder.AddNamedSystem(name, ImageToLcmImageArrayT(do_compress=True))
    color = encoder.DeclareImageInputPort[PixelType.kRgba8U]("color")
    depth = encoder.DeclareImageInputPort[PixelType.kDepth16U]("depth")
    return encoder, color, depth


@dataclass
class CameraLink:
    color: OutputPort
    depth: OutputPort
    label: OutputPort
    frames: OutputPort  # Python-decoded frames, for the watchdog
    stream: FrameStream


def add_lcm_camera(builder: DiagramBuilder, lcm, name: str, channel: str, age_limit: float) -> CameraLink:
    cpp = add_subscriber(builder, f"{name}_camera_subscriber", channel, lcmt_image_array, lcm, cpp=True)
    images = builder.AddNamedSystem(f"{name}_camera_images", LcmImageArrayToImages())
    builder.Connect(cpp.get_output_port(), images.get_input_port())
    watch = add_subscriber(builder, f"{name}_camera_watch", channel, lcmt_image_array, lcm)
    return CameraLink(
        color=images.GetOutputPort("color_image"),
        depth=images.GetOutputPort("depth_image"),
        label=images.GetOutputPort("label_image"),
        frames=watch.get_output_port(),
        stream=FrameStream(f"{name}_camera", channel, lcmt_image_array(), age_limit),
    )
