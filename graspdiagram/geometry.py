"""Rigid-transform helpers every layer uses: 4x4 homogeneous matrices and a camera look-at.

Pure numpy (and pydrake.math for look_at's RigidTransform); nothing of graspdiagram.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

# The world's up, +Z of W: the table's normal (station/scene.py puts W on the table top).
UP_W = np.array([0.0, 0.0, 1.0])
UP_W.setflags(write=False)


def frame_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """The 4x4 transform whose rotation columns are x, y, z and whose translation is origin."""
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, y, z])
    X[:3, 3] = origin
    return X


def inverse(X: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform (transpose the rotation, no general matrix inverse)."""
    Xi = np.eye(4)
    Xi[:3, :3] = X[:3, :3].T
    Xi[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return Xi


def transform_points(X: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Points p (..., 3) in frame F to frame W, with X = X_WF."""
    return np.asarray(p, float) @ X[:3, :3].T + X[:3, 3]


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
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), eye)


def random_view_of(target: Sequence[float], rng: np.random.Generator, distance: tuple[float, float] = (0.45, 0.7),
                   elevation_deg: tuple[float, float] = (45.0, 85.0)) -> RigidTransform:
    """A camera pose looking at `target` from a viewpoint drawn from `rng` (in this order: the
    distance, the elevation above the horizontal, the azimuth), as a demonstration shows an object."""
    target = np.asarray(target, float)
    r = rng.uniform(*distance)
    elevation = math.radians(rng.uniform(*elevation_deg))
    azimuth = rng.uniform(-math.pi, math.pi)
    eye = target + r * np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                                 math.sin(elevation)])
    return look_at(eye, target)
