"""The robot's own gripper in its wrist camera's view, as a mask for the segmenter.

The wrist camera rides on the gripper, so the gripper's parts lie in a fixed region of its image
for a given finger opening. `SelfMask` projects the gripper's shape (the fingers at the opening
measured on `gripper_state`, the palm behind them: boxes in the grasp frame G, as the arms'
GripperEnvelope gives them, slightly grown) into the image, and marks a pixel as the robot's
only where its depth agrees with one of those boxes along that pixel's ray. An object nearer
than the fingertips but outside the fingers' boxes (the top of a tall object under the observe
pose) stays whole; the same in simulation and on hardware, from geometry alone.

Inputs `depth_image` (ImageDepth32F) and `gripper_state` ([width (m), ...]; unconnected: the
widest opening); output `exclude_mask` ((H, W) bool, True on the robot).

(The rule before it, every pixel nearer than the fingertips plus a margin, masked the top of
anything tall: tests/test_self_mask.py keeps that case.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F

from graspdiagram.values import CameraIntrinsics


@dataclass(frozen=True)
class GripperShape:
    """The gripper's parts in its grasp frame G (+Z_G the approach, +Y_G the closing axis), in
    metres: the fields of the arms' GripperEnvelope (station/arms.py), passed in as numbers."""

    finger_half_x: float
    finger_thickness: float
    tip_z: float
    palm_half_x: float
    palm_half_y: float
    palm_z: float
    max_width: float

    @classmethod
    def from_envelope(cls, envelope, max_width: float) -> "GripperShape":
        """From any object with GripperEnvelope's fields (perception/ does not import station/)."""
        return cls(float(envelope.finger_half_x), float(envelope.finger_thickness), float(envelope.tip_z),
                   float(envelope.palm_half_x), float(envelope.palm_half_y), float(envelope.palm_z),
                   float(max_width))

    def boxes_G(self, width: float, behind: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """(low corner, high corner) in G of each finger at opening `width` and of the palm,
        which reaches back to z_G = `behind` (the camera's side)."""
        w = float(np.clip(width, 0.0, self.max_width)) / 2
        fx, t = self.finger_half_x, self.finger_thickness
        z0, z1 = self.palm_z, self.tip_z
        return [
            (np.array([-fx, w, z0]), np.array([fx, w + t, z1])),
            (np.array([-fx, -w - t, z0]), np.array([fx, -w, z1])),
            (np.array([-self.palm_half_x, -self.palm_half_y, behind]),
             np.array([self.palm_half_x, self.palm_half_y, self.palm_z])),
        ]


@dataclass(frozen=True)
class SelfMaskConfig:
    grow: float = 0.006  # each box grown by this on every side (model and mounting error)
    depth_margin: float = 0.01  # a pixel's depth may lie this far outside a box's span on its ray


def gripper_mask(depth: np.ndarray, intrinsics: CameraIntrinsics, X_GC: RigidTransform, shape: GripperShape,
                 width: float, config: SelfMaskConfig = SelfMaskConfig()) -> np.ndarray:
    """(H, W) bool: pixels whose depth lies inside a gripper box along their ray (see the module
    docstring). `depth`: metres along the optical axis (0, NaN or inf: no reading)."""
    return _ray_spans(intrinsics, X_GC, shape, width, config).covers(depth)


@dataclass(frozen=True)
class _Spans:
    """The pixels whose ray runs through a gripper box, and per box the depth span inside it."""

    shape: tuple[int, int]
    index: np.ndarray  # (N,) flat pixel indices of the rays that hit some box
    near: np.ndarray  # (K, N) float32 per box (inf where the ray misses it)
    far: np.ndarray  # (K, N) float32 (-inf where it misses)

    def covers(self, depth: np.ndarray) -> np.ndarray:
        d = np.asarray(depth, np.float32).reshape(-1)[self.index]
        with np.errstate(invalid="ignore"):
            hit = (np.isfinite(d) & (d > 0)) & ((d[None] >= self.near) & (d[None] <= self.far)).any(axis=0)
        out = np.zeros(self.shape[0] * self.shape[1], bool)
        out[self.index[hit]] = True
        return out.reshape(self.shape)


def _ray_spans(intrinsics: CameraIntrinsics, X_GC: RigidTransform, shape: GripperShape, width: float,
               config: SelfMaskConfig) -> _Spans:
    h, w = int(intrinsics.height), int(intrinsics.width)
    R_GC, p_GC = X_GC.rotation().matrix(), X_GC.translation()
    R_CG, p_CG = R_GC.T, -R_GC.T @ p_GC
    camera_z_G = float(p_GC[2])
    g = config.grow
    index_parts, near_parts, far_parts = [], [], []
    boxes = [(lo - g, hi + g) for lo, hi in shape.boxes_G(width, behind=min(camera_z_G, shape.palm_z))]
    for k, (lo, hi) in enumerate(boxes):
        # the pixels the box can cover: its corners projected (those at or behind the camera
        # plane put it on the image's edge), then only those rays are traced
        corners_G = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        c_C = corners_G @ R_CG.T + p_CG
        if (c_C[:, 2] <= 0).all():
            continue
        z = np.maximum(c_C[:, 2], 1e-3)
        us = intrinsics.fx * c_C[:, 0] / z + intrinsics.cx
        vs = intrinsics.fy * c_C[:, 1] / z + intrinsics.cy
        u0, u1 = int(np.clip(np.floor(us.min()) - 1, 0, w)), int(np.clip(np.ceil(us.max()) + 2, 0, w))
        v0, v1 = int(np.clip(np.floor(vs.min()) - 1, 0, h)), int(np.clip(np.ceil(vs.max()) + 2, 0, h))
        if u1 <= u0 or v1 <= v0:
            continue
        v, u = np.mgrid[v0:v1, u0:u1].astype(np.float32)
        # the ray p(t) = t d in C, with d_z = 1 so that t is the depth image's value; in G:
        # p_GC + t R_GC d
        d_C = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
                        np.ones_like(u)], -1)
        d_G = d_C @ R_GC.T.astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lo - p_GC).astype(np.float32) / d_G
            t2 = (hi - p_GC).astype(np.float32) / d_G
        par = np.abs(d_G) < 1e-9  # a ray parallel to a slab: always inside it or never
        inside = (p_GC >= lo) & (p_GC <= hi)
        tmin = np.where(par, np.where(inside, -np.inf, np.inf), np.fmin(t1, t2)).max(axis=-1)
        tmax = np.where(par, np.where(inside, np.inf, -np.inf), np.fmax(t1, t2)).min(axis=-1)
        hit = (tmax >= tmin) & (tmax > 0)
        vv, uu = np.nonzero(hit)
        index_parts.append(((vv + v0) * w + uu + u0).astype(np.int64))
        near_parts.append((k, np.maximum(tmin[hit], 0.0) - config.depth_margin))
        far_parts.append((k, tmax[hit] + config.depth_margin))
    if not index_parts:
        empty = np.zeros((len(boxes), 0), np.float32)
        return _Spans((h, w), np.zeros(0, np.int64), empty, empty)
    index, inverse = np.unique(np.concatenate(index_parts), return_inverse=True)
    near = np.full((len(boxes), len(index)), np.inf, np.float32)
    far = np.full((len(boxes), len(index)), -np.inf, np.float32)
    offset = 0
    for part, (k, n_k), (_, f_k) in zip(index_parts, near_parts, far_parts):
        sel = inverse[offset:offset + len(part)]
        near[k, sel] = n_k
        far[k, sel] = f_k
        offset += len(part)
    return _Spans((h, w), index, near, far)


class SelfMask(LeafSystem):
    """See the module docstring. X_GC: the wrist camera in G; shape: the gripper's parts."""

    def __init__(self, X_GC: RigidTransform, intrinsics: CameraIntrinsics, shape: GripperShape,
                 config: SelfMaskConfig = SelfMaskConfig(), width_step: float = 0.002):
        super().__init__()
        self.X_GC, self.intrinsics, self.shape, self.config = X_GC, intrinsics, shape, config
        self.width_step = width_step
        self._cache: dict[int, _Spans] = {}  # by the opening in width_step units (a pure function of it)
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._gripper = self.DeclareVectorInputPort("gripper_state", 3)
        self.DeclareAbstractOutputPort("exclude_mask", lambda: AbstractValue.Make(np.zeros((0, 0), bool)),
                                       self._calc)

    def spans(self, width: float) -> _Spans:
        key = int(round(float(width) / self.width_step))
        spans = self._cache.get(key)
        if spans is None:
            if len(self._cache) > 32:
                self._cache.clear()
            spans = _ray_spans(self.intrinsics, self.X_GC, self.shape, key * self.width_step, self.config)
            self._cache[key] = spans
        return spans

    def _calc(self, context, value) -> None:
        depth = self._depth.Eval(context).data[:, :, 0]
        if depth.shape != (self.intrinsics.height, self.intrinsics.width):
            value.set_value(np.zeros(depth.shape, bool))  # no image yet (or another camera's)
            return
        width = float(self._gripper.Eval(context)[0]) if self._gripper.HasValue(context) else self.shape.max_width
        value.set_value(self.spans(width).covers(depth))

