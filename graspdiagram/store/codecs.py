"""Blob encodings for the store: images as PNG, arrays as .npy bytes, details as JSON.

Never pickle: .npy is read with allow_pickle=False, so a store file cannot run code on load.
PNG is lossless, so an image read back equals the one written, pixel for pixel.
"""

from __future__ import annotations

import io
import json

import cv2
import numpy as np

from graspdiagram.errors import StoreError


def encode_array(array: np.ndarray) -> bytes:
    """An array as .npy bytes (dtype and shape kept; object arrays refused)."""
    array = np.asarray(array)
    if array.dtype.hasobject:
        raise StoreError(
            f"cannot store an array of Python objects (dtype {array.dtype})",
            "pass a numeric numpy array",
        )
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(array), allow_pickle=False)
    return buffer.getvalue()


def decode_array(blob: bytes) -> np.ndarray:
    try:
        return np.load(io.BytesIO(blob), allow_pickle=False)
    except (ValueError, OSError, EOFError) as err:
        raise StoreError(
            f"a stored array is unreadable ({err})",
            "the store file is damaged: restore it from an export (graspdiagram objects import)",
        ) from err


def encode_rgb_png(image: np.ndarray) -> bytes:
    """An (h, w, 3) uint8 RGB image as PNG bytes."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8 or image.size == 0:
        raise StoreError(
            f"an image must be a non-empty (h, w, 3) uint8 RGB array, got {image.dtype} {image.shape}",
            "convert it with np.asarray(image, np.uint8) and drop any alpha channel",
        )
    ok, png = cv2.imencode(".png", np.ascontiguousarray(image[:, :, ::-1]))
    if not ok:
        raise StoreError("PNG encoding of an image failed", "check the image array")
    return png.tobytes()


def decode_rgb_png(blob: bytes) -> np.ndarray:
    bgr = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise StoreError(
            "a stored PNG image is unreadable",
            "the store file is damaged: restore it from an export (graspdiagram objects import)",
        )
    return np.ascontiguousarray(bgr[:, :, ::-1])


def encode_mask_png(mask: np.ndarray) -> bytes:
    """An (h, w) bool mask as an 8-bit PNG (0 / 255)."""
    mask = np.asarray(mask)
    if mask.ndim != 2 or mask.size == 0:
        raise StoreError(
            f"a mask must be a non-empty (h, w) array, got shape {mask.shape}",
            "pass the object's boolean mask",
        )
    ok, png = cv2.imencode(".png", np.where(mask.astype(bool), 255, 0).astype(np.uint8))
    if not ok:
        raise StoreError("PNG encoding of a mask failed", "check the mask array")
    return png.tobytes()


def decode_mask_png(blob: bytes) -> np.ndarray:
    gray = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_GRAYSCALE)
    if gray is None:
        raise StoreError(
            "a stored PNG mask is unreadable",
            "the store file is damaged: restore it from an export (graspdiagram objects import)",
        )
    return gray > 127


def encode_json(value: dict) -> str:
    try:
        return json.dumps(value, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise StoreError(
            f"the 'extra' details are not JSON-serialisable ({err})",
            "keep only str, int, float, bool, None, lists and dicts in extra (convert arrays with .tolist())",
        ) from err


def decode_json(text: str | None) -> dict:
    return json.loads(text) if text else {}
