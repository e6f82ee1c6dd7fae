"""Reading the registration inputs from files: images, depth images, intrinsics, camera poses.

Depth: .npy (float, metres) or a 16-bit PNG/TIFF (integer units, millimetres by default, as
RealSense and most RGB-D drivers write them); 0 means no reading. Intrinsics: "fx,fy,cx,cy"
or a JSON file {"fx":..,"fy":..,"cx":..,"cy":..}. Camera pose: a JSON file holding a 4x4
matrix (a list of 4 rows) or {"X_WC": [[...]]}.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from graspdiagram.atomic import write_bytes
from graspdiagram.errors import PerceptionError
from graspdiagram.values import CameraIntrinsics


def read_rgb(path: str | Path) -> np.ndarray:
    p = Path(path)
    if not p.is_file():
        raise PerceptionError(f"image {p} does not exist", "give the path of a PNG or JPEG image")
    bgr = cv2.imread(str(p), cv2.IMREAD_COLOR)
    if bgr is None:
        raise PerceptionError(f"{p} is not an image OpenCV can read", "give a PNG or JPEG file")
    return np.ascontiguousarray(bgr[:, :, ::-1])


def read_depth(path: str | Path, scale: float = 0.001) -> np.ndarray:
    """(H, W) float32 metres; NaN where there is no reading."""
    p = Path(path)
    if not p.is_file():
        raise PerceptionError(f"depth image {p} does not exist", "give a .npy (metres) or 16-bit PNG (mm)")
    if p.suffix.lower() == ".npy":
        try:
            depth = np.load(str(p), allow_pickle=False).astype(np.float32)
        except ValueError as err:
            raise PerceptionError(f"{p} is not a plain numeric .npy array ({err})",
                                  "save the depth with numpy.save (float metres)") from err
    else:
        raw = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if raw is None:
            raise PerceptionError(f"{p} is not an image OpenCV can read", "give a 16-bit PNG or a .npy")
        if raw.ndim == 3:
            raise PerceptionError(f"depth image {p} has {raw.shape[2]} channels",
                                  "give a single-channel depth image (16-bit PNG, millimetres)")
        depth = raw.astype(np.float32)
        if raw.dtype != np.float32:
            depth *= scale
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[:, :, 0]
    if depth.ndim != 2:
        raise PerceptionError(f"depth image {p} has shape {depth.shape}", "give an (H, W) depth image")
    depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    return depth


def parse_intrinsics(text: str | None, width: int, height: int) -> CameraIntrinsics | None:
    if text is None:
        return None
    p = Path(text)
    if p.is_file():
        try:
            data = json.loads(p.read_text())
            values = [float(data[k]) for k in ("fx", "fy", "cx", "cy")]
        except (ValueError, KeyError, TypeError) as err:
            raise PerceptionError(f"intrinsics file {p} is not JSON with fx, fy, cx, cy ({err})",
                                  'write {"fx": 600, "fy": 600, "cx": 319.5, "cy": 239.5}') from err
    else:
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            values = []
        if len(values) != 4:
            raise PerceptionError(f"cannot read intrinsics from '{text}'",
                                  "give --intrinsics fx,fy,cx,cy (pixels) or a JSON file")
    fx, fy, cx, cy = values
    if fx <= 0 or fy <= 0:
        raise PerceptionError("focal lengths must be positive", "give --intrinsics fx,fy,cx,cy in pixels")
    return CameraIntrinsics(width, height, fx, fy, cx, cy)


def read_pose(path: str | Path | None) -> np.ndarray | None:
    if path is None:
        return None
    p = Path(path)
    try:
        data = json.loads(p.read_text())
        if isinstance(data, dict):
            data = data.get("X_WC", data.get("pose"))
        X = np.asarray(data, float)
    except (OSError, ValueError, TypeError) as err:
        raise PerceptionError(f"cannot read a camera pose from {p} ({err})",
                              "write the 4x4 camera pose X_WC as JSON (a list of 4 rows)") from err
    if X.shape != (4, 4) or not np.allclose(X[3], [0, 0, 0, 1]):
        raise PerceptionError(f"camera pose in {p} is not a 4x4 homogeneous transform",
                              "write X_WC as 4 rows of 4 numbers, the last row 0 0 0 1")
    return X


def write_png_atomic(path: str | Path, image: np.ndarray) -> None:
    """Writes a PNG through a temporary file in the same folder (never a half-written file)."""
    p = Path(path)
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise PerceptionError(f"cannot encode {p} as PNG", "write to a .png path")
    write_bytes(p, buf.tobytes())
