"""Texture images as Drake's VTK renderer reads them: 8-bit PNG only.

RenderEngineVtk hands every diffuse map to vtkPNGReader whatever its name: a JPEG, BMP or TIFF
makes VTK print a page of errors (a vtkInformation dump, "3D texture maps currently are not
supported!") and renders untextured; a 16-bit PNG draws a Drake warning; a corrupt PNG can
crash the process in libpng. So each image is decoded once here, before the renderer sees it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from graspdiagram.data.prep_notes import Note

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_FORMATS = ((b"\xff\xd8", "JPEG"), (b"BM", "BMP"), (b"II*\x00", "TIFF"), (b"MM\x00*", "TIFF"),
            (b"RIFF", "WebP"), (PNG_SIGNATURE, "PNG"))


@dataclass
class TextureCheck:
    """`png` is None when the file can be used as it is, else the 8-bit PNG bytes to use
    instead; `problem` says why ("JPEG", "16-bit PNG"), `readable` False when nothing decodes."""

    readable: bool
    png: bytes | None = None
    problem: str = ""


def check_texture(path: Path) -> TextureCheck:
    data = Path(path).read_bytes()
    image = _decode(data) if data else None
    if image is None or image.size == 0:
        return TextureCheck(readable=False)
    kind = next((name for magic, name in _FORMATS if data.startswith(magic)), "non-PNG")
    if kind == "PNG" and image.dtype == np.uint8:
        return TextureCheck(readable=True)
    bits = {"uint16": "16-bit ", "float32": "floating-point ", "float64": "floating-point "}.get(image.dtype.name, "")
    if image.dtype == np.uint16:
        image = (image // 257).astype(np.uint8)
    elif image.dtype != np.uint8:  # float images (TIFF, EXR): values in [0, 1]
        image = (np.clip(np.nan_to_num(image.astype(np.float64)), 0.0, 1.0) * 255).round().astype(np.uint8)
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        return TextureCheck(readable=False)
    return TextureCheck(readable=True, png=encoded.tobytes(), problem=f"{bits}{kind}")


def renderable_texture(image: Path, shown) -> tuple[Path | None, bytes | Path | None, Note | None]:
    """(the file to name instead of `image`, what to write there: its bytes or the file to copy,
    a note of the change) for an existing texture image; (None, None, note) where it is
    unreadable and must be dropped. A converted image goes beside the original (name.jpg.png),
    never over another file. `shown(path)` names a file in notes."""
    check = check_texture(image)
    if not check.readable:
        return None, None, Note("ignored", f"the unreadable texture image {shown(image)}")
    if check.png is None:
        return image, image, None
    return (image.with_name(image.name + ".png"), check.png,
            Note("converted", f"the {check.problem} texture image {shown(image)} to 8-bit PNG"))


def _decode(data: bytes) -> np.ndarray | None:
    """The image in `data`, or None; OpenCV's own complaints about a broken file are muted (the
    caller reports the file once)."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    finally:
        cv2.utils.logging.setLogLevel(level)
