"""The RealSense bridge: colour + depth aligned to the colour camera -> lcmt_image_array on the
camera's channel (the hardware station's camera_prefix + NAME, "wrist" by default).

Frames go out through the sending side every camera of this project uses
(graspdiagram.station.hardware.camera.add_image_array_encoder): colour RGBA8 and depth as
zlib-compressed 16-bit millimetres, which the station's LcmImageArrayToImages turns back into
ImageRgba8U and ImageDepth32F (metres). Each message's header.utime is the wall-clock time the
frame reached the bridge (the station counts frames by arrival; the camera's own clock need
not match).

RealSenseSource reads a live camera (optionally by serial) or plays a recording (.bag / .db3,
as librealsense's recorder writes them), through pyrealsense2, imported when it opens.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
from drake import lcmt_image_array
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import ImageDepth16U, ImageRgba8U

from graspdiagram.errors import DriverError
from graspdiagram.station.hardware.bus import add_publisher
from graspdiagram.station.hardware.camera import add_image_array_encoder
from graspdiagram.station.hardware.clock import wall_utime

PLAYBACK_POLL_MS = 100
REALSENSE_FIX = ("pip install 'pyrealsense2==2.59.*' (and, on Debian or Ubuntu, apt-get install libusb-1.0-0) "
                 "on the computer the camera is plugged into")


@dataclass(frozen=True)
class RgbdFrame:
    color: np.ndarray  # H x W x 3 uint8, RGB
    depth_mm: np.ndarray  # H x W uint16, millimetres aligned to the colour image (0: no depth)


class FrameSource(Protocol):
    def next_frame(self) -> RgbdFrame | None:
        """The next frame (blocking); None when a recording has ended."""

    def close(self) -> None: ...


class ImageArraySender:
    """RgbdFrame -> one lcmt_image_array on `channel`."""

    def __init__(self, lcm, channel: str, width: int, height: int):
        builder = DiagramBuilder()
        encoder, color, depth = add_image_array_encoder(builder, "image_array")
        publisher = add_publisher(builder, "image_publisher", channel, lcmt_image_array, lcm, 0.0, cpp=True)
        builder.Connect(encoder.image_array_t_msg_output_port(), publisher.get_input_port())
        builder.ExportInput(color, "color")
        builder.ExportInput(depth, "depth")
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._color, self._depth = ImageRgba8U(width, height), ImageDepth16U(width, height)
        self._color.mutable_data[..., 3] = 255

    def send(self, frame: RgbdFrame, utime: int) -> None:
        height, width = frame.depth_mm.shape
        if (self._color.width(), self._color.height()) != (width, height):
            self._color.resize(width, height)
            self._depth.resize(width, height)
            self._color.mutable_data[..., 3] = 255
        self._color.mutable_data[..., :3] = frame.color
        self._depth.mutable_data[..., 0] = frame.depth_mm
        self._diagram.get_input_port(0).FixValue(self._context, self._color)
        self._diagram.get_input_port(1).FixValue(self._context, self._depth)
        self._context.SetTime(utime * 1e-6)  # the encoder stamps header.utime with the context time
        self._diagram.ForcedPublish(self._context)


class RealSenseBridge:
    def __init__(self, lcm, source: FrameSource, channel: str, width: int, height: int,
                 clock: Callable[[], int] = wall_utime):
        self._source, self._clock = source, clock
        self._sender = ImageArraySender(lcm, channel, width, height)
        self.frames_sent = 0

    def tick(self) -> bool:
        """Sends the next frame; False when the source has ended."""
        frame = self._source.next_frame()
        if frame is None:
            return False
        self._sender.send(frame, self._clock())
        self.frames_sent += 1
        return True


def import_realsense():
    try:
        return importlib.import_module("pyrealsense2")
    except ImportError as err:
        raise DriverError(f"the RealSense bridge needs pyrealsense2, which is not importable here ({err})",
                          REALSENSE_FIX) from err


class RealSenseSource:
    """A RealSense camera (`serial`: a given one) or a recording (`playback`), colour RGB8 and
    depth Z16 at width x height and fps, depth aligned to colour and converted to millimetres.
    A live camera silent for `timeout_ms` raises DriverError; a recording ends with None."""

    def __init__(self, width: int = 640, height: int = 480, fps: int = 15, serial: str = "",
                 playback: Path | None = None, timeout_ms: int = 2000):
        rs = import_realsense()
        self._rs, self._timeout_ms = rs, timeout_ms
        config = rs.config()
        if playback is not None:
            if not Path(playback).is_file():
                raise DriverError(f"recording {playback} does not exist", "give the path of a .bag or .db3 recording")
            config.enable_device_from_file(str(playback), repeat_playback=False)
        elif serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        self._pipeline = rs.pipeline()
        try:
            if playback is not None:  # every recorded frame, as fast as it is read: set before it starts playing
                config.resolve(rs.pipeline_wrapper(self._pipeline)).get_device().as_playback().set_real_time(False)
            profile = self._pipeline.start(config)
        except RuntimeError as err:
            raise DriverError(f"the RealSense pipeline did not start: {err}",
                              "check the camera's USB 3 connection and serial (rs-enumerate-devices), or the "
                              "recording's streams and size") from err
        device = profile.get_device()
        self._player = device.as_playback() if playback is not None else None
        self._depth_scale_mm = device.first_depth_sensor().get_depth_scale() * 1000.0
        self._align = rs.align(rs.stream.color)

    def next_frame(self) -> RgbdFrame | None:
        while True:
            playing = self._player is not None
            ok, frames = self._pipeline.try_wait_for_frames(PLAYBACK_POLL_MS if playing else self._timeout_ms)
            if not ok and playing:
                if self._player.current_status() == self._rs.playback_status.stopped:
                    return None  # the recording has ended
                continue
            if not ok:
                raise DriverError(f"the RealSense camera sent no frame for {self._timeout_ms} ms",
                                  "check the camera's USB 3 connection (rs-enumerate-devices) and restart the bridge")
            frames = self._align.process(frames)
            color, depth = frames.get_color_frame(), frames.get_depth_frame()
            if color and depth:
                break
        raw = np.asanyarray(depth.get_data())
        depth_mm = raw if abs(self._depth_scale_mm - 1.0) < 1e-6 else \
            np.clip(np.rint(raw * self._depth_scale_mm), 0, 65535)
        return RgbdFrame(color=np.array(color.get_data(), np.uint8), depth_mm=np.array(depth_mm, np.uint16))

    def close(self) -> None:
        self._pipeline.stop()
