"""Ray-cast depth images of objects made of boxes lying on a table at z = 0 (tests of the size
cue, grasp transfer and the supervisor): exact depth, exact masks, any camera pose; and the
record registration would store for such an object."""

import numpy as np

from graspdiagram.geometry import frame_from_axes, inverse, look_at, transform_points
from graspdiagram.learning.cpcvv.align import canonical_rotation
from graspdiagram.perception.segmentation.base import make_segment
from graspdiagram.perception.size_cue import SIZE_KEY, measure_points, segment_points_C
from graspdiagram.registration.grasp_from_hand import object_frame
from graspdiagram.values import CameraIntrinsics, LearnedObject, ParallelGrasp, Segment

INTRINSICS = CameraIntrinsics.from_fov_y(320, 240, np.radians(45.0))

# A hammer-like object: a long handle and a heavier head at +x (asymmetric along its axis, so
# the mask's skew fixes the axis's sign). Boxes as (centre, half sizes) in O; O sits on the table.
HAMMER = [((0.0, 0.0, 0.012), (0.08, 0.012, 0.012)),
          ((0.085, 0.0, 0.02), (0.02, 0.04, 0.02))]


def scaled(boxes, sx=1.0, sy=1.0):
    """The boxes stretched along x (and y) about O."""
    return [((c[0] * sx, c[1] * sy, c[2]), (h[0] * sx, h[1] * sy, h[2])) for c, h in boxes]


def object_pose(x: float, y: float, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return frame_from_axes(np.array([c, s, 0.0]), np.array([-s, c, 0.0]), np.array([0, 0, 1.0]),
                           np.array([x, y, 0.0]))


def camera_above(target, height: float, offset=(0.0, 0.0)) -> np.ndarray:
    """A camera `height` above the table looking at `target` (from `offset` beside it)."""
    eye = (target[0] + offset[0], target[1] + offset[1], height)
    return look_at(eye, (target[0], target[1], 0.0), up=(1.0, 0.0, 0.0)).GetAsMatrix4()


def render(boxes, X_WO: np.ndarray, X_WC: np.ndarray, intrinsics: CameraIntrinsics = INTRINSICS):
    """(depth (H, W) metres along +Z_C, object mask (H, W) bool); the table fills the rest."""
    v, u = np.mgrid[0:intrinsics.height, 0:intrinsics.width]
    d_C = intrinsics.backproject(u.ravel(), v.ravel(), np.ones(u.size))
    d_W = d_C @ X_WC[:3, :3].T
    o_W = X_WC[:3, 3]
    t_best = np.full(u.size, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = -o_W[2] / d_W[:, 2]
    t_table[t_table <= 0] = np.inf
    X_OW = inverse(X_WO)
    o_O = X_OW[:3, :3] @ o_W + X_OW[:3, 3]
    d_O = d_W @ X_OW[:3, :3].T
    for centre, half in boxes:
        lo = np.asarray(centre) - np.asarray(half) - o_O
        hi = np.asarray(centre) + np.asarray(half) - o_O
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = lo / d_O, hi / d_O
        t_near = np.nanmax(np.minimum(t1, t2), axis=1)
        t_far = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (t_near <= t_far) & (t_near > 0)
        t_best = np.where(hit & (t_near < t_best), t_near, t_best)
    mask = np.isfinite(t_best)
    t = np.where(mask, t_best, t_table)
    depth = (t * d_C[:, 2]).reshape(intrinsics.height, intrinsics.width)  # d_C has z = 1
    return depth, mask.reshape(intrinsics.height, intrinsics.width)


def segment_of(boxes, X_WO, X_WC, intrinsics: CameraIntrinsics = INTRINSICS):
    """(segment, depth) of the object as the camera sees it (grey image, exact mask)."""
    depth, mask = render(boxes, X_WO, X_WC, intrinsics)
    rgb = np.zeros((intrinsics.height, intrinsics.width, 3), np.uint8)
    rgb[mask] = (180, 60, 40)
    return make_segment(mask, rgb, depth, intrinsics), depth


def aligned_rotation(obj: LearnedObject, segment: Segment) -> float:
    """What the Matcher reports as `aligned_rotation` (learning/cpcvv/match.py)."""
    rot = canonical_rotation(obj.mask) - canonical_rotation(segment.crop_mask)
    return float((rot + np.pi) % (2 * np.pi) - np.pi)


def top_grasp(x: float, z: float) -> np.ndarray:
    """G in the true object frame: from above, closing across the handle at x, centre height z."""
    return frame_from_axes(np.array([-1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, -1.0]),
                           np.array([x, 0.0, z]))


def learned_hammer(X_WO_true, X_WC, X_OtrueG, width=0.044, extra=True):
    """What registration stores for the hammer at X_WO_true seen by camera X_WC with the grasp
    (registration/register.py's extra fields; none of them with extra=False, an old record)."""
    segment, depth = segment_of(HAMMER, X_WO_true, X_WC)
    points_W = transform_points(X_WC, segment_points_C(segment, depth, INTRINSICS))
    X_WO = object_frame(points_W)
    X_OG = inverse(X_WO) @ X_WO_true @ X_OtrueG
    K = INTRINSICS
    details = {"X_WO": X_WO.tolist(), "X_WC_object": X_WC.tolist(),
               "intrinsics": [K.width, K.height, K.fx, K.fy, K.cx, K.cy],
               SIZE_KEY: measure_points(points_W, np.array([0.0, 0.0, 1.0])).as_dict()} if extra else {}
    return LearnedObject("hammer", np.zeros(4, np.float32), segment.crop_rgb, segment.crop_mask,
                         segment.principal_axis, grasp=ParallelGrasp(X_OG, width), extra=details)
