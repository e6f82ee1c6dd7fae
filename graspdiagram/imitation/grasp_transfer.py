"""Grasp transfer: the grasp a person showed at registration becomes a gripper pose for the
object where the Matcher found it (seed 000, section III-C).

The stored grasp is G in the object frame O (registration/grasp_from_hand.py). For a found
segment the new X_WO is rebuilt the way registration built it:
- origin: the 3D centroid of the segment's depth points, in W;
- +Z_O: the table normal (up);
- +X_O: the stored +X_O turned by the Matcher's aligned rotation. The stored +X_O is projected
  into the registration camera's image, turned there by the rotation (rad, +u toward +v, the
  stored image into the found segment's pose), and the turned image direction at the found
  segment's centroid is lifted back onto the horizontal plane through the centroid with the
  current camera. So cameras that look at the table at an angle, or from other poses than at
  registration, give the same yaw.
Then X_WG = X_WO X_OG (grasp_from_hand.transfer_grasp), and the approach (pre-grasp) pose backs
off along the stored grasp's approach axis -Z_G: the approach the person's hand came from.

Two checks against the found object's depth points follow. Where the object is wider across the
closing axis than the person's fingers opened, the Matcher's rotation is taken to be a quarter or
half turn off (a near-symmetric outline) and the first of those turns whose grasp fits is used.
Where a neighbour stands in the way of the fingers or the palm, grasp_clearance.py picks the
nearest grasp of the same object that clears it.

A plan the arm cannot carry out is refused with a reason (a GraspPlan with ok False, not an
exception): G or the pre-grasp out of the arm's reach (distance from the arm's base), or a
fingertip below the table top plus a margin by more than `max_raise` (less is raised clear).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspdiagram.errors import PerceptionError
from graspdiagram.geometry import frame_from_axes, inverse, transform_points
from graspdiagram.imitation.grasp_clearance import (
    ClearanceConfig,
    clearest_grasp,
    obstacle_points_W,
    target_mask,
    width_across,
)
from graspdiagram.perception.size_cue import segment_points_C
from graspdiagram.registration.grasp_from_hand import transfer_grasp
from graspdiagram.station.arms import GripperEnvelope
from graspdiagram.geometry import UP_W
from graspdiagram.values import CameraIntrinsics, LearnedObject, Segment



@dataclass(frozen=True)
class GraspTransferConfig:
    base_W: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the arm's base, in W
    min_reach: float = 0.15  # metres from the base: closer is inside the arm's own body
    arm_reach: float = 0.855  # the arm's maximum reach (ArmSpec.reach; the imitation diagram sets its arm's)
    reach_margin: float = 0.055  # grasps stay this much inside it (the wrist and the approach need room)
    table_z: float = 0.0  # the table top's height in W
    table_margin: float = 0.005  # fingertips must stay this far above the table top
    gripper: GripperEnvelope = GripperEnvelope()  # the imitation diagram sets its arm's (default: the 2F-85)
    approach_distance: float = 0.10  # the pre-grasp pose backs off this far along -Z_G
    # The fingers open only as wide as the found object is across the closing axis (from its
    # depth points) plus this clearance on each side, so that in clutter they miss the
    # neighbours; never wider than the stored grasp's width.
    approach_clearance: float = 0.012
    finger_band: float = 0.02  # how far along +X_G from G the fingers (and so that width) reach
    # A person pinches a flat object lower than a gripper may: fingertips that would go at most
    # this far below the table top plus margin raise the grasp by that much; deeper is refused.
    max_raise: float = 0.008
    # The person's wrist leans toward where they stand; the gripper need not: an approach
    # leaning more than this from straight down is turned upright about the closing axis
    # (None keeps the demonstrated lean). Chosen on the dev set (docs/results).
    max_tilt_deg: float | None = 0.0
    # Where neighbours stand in the way of the fingers or the palm, a nearby grasp of the same
    # object that clears them (grasp_clearance.py; None: the taught grasp as it is).
    clearance: ClearanceConfig | None = field(default_factory=ClearanceConfig)

    @property
    def max_reach(self) -> float:
        """Metres from the base a grasp and its approach pose may be."""
        return self.arm_reach - self.reach_margin


@dataclass
class GraspPlan:
    """Where the gripper goes for a found object, or why it does not go."""

    ok: bool
    reason: str = ""  # why not, for the user ("" when ok)
    X_WG: np.ndarray | None = None  # the grasp pose
    X_WPregrasp: np.ndarray | None = None  # the approach pose, before closing in
    X_WO: np.ndarray | None = None  # the object frame rebuilt for the found segment
    width: float = 0.0  # the stored grasp's opening width (metres)
    approach_width: float = 0.0  # how wide to open on the way in (0: the gripper's widest)
    object_width: float = 0.0  # the found object's width across the closing axis, from depth (0: unknown)
    details: dict = field(default_factory=dict)  # reach, lowest fingertip z, yaw, adjustments

    def adjustments(self) -> str:
        """What the plan changed from the grasp as transferred, in words ("" for nothing)."""
        d, said = self.details, []
        if d.get("rotation_turned_deg"):
            said.append(f"turned {d['rotation_turned_deg']:+.0f} deg (the taught opening did not go round it)")
        if d.get("clearance_yaw_deg") or d.get("clearance_slide_m"):
            said.append(f"turned {d['clearance_yaw_deg']:+.0f} deg and slid {100 * d['clearance_slide_m']:+.0f} cm "
                        f"to clear a neighbour ({d['struck_points_taught']} -> {d['struck_points']} points in the way)")
        if d.get("raised_m"):
            said.append(f"raised {1000 * d['raised_m']:.0f} mm clear of the table")
        return "; ".join(said)


def _refuse(reason: str, **details) -> GraspPlan:
    return GraspPlan(False, reason, details=details)


def _image_angle(p0_W, p1_W, X_WC: np.ndarray, intrinsics: CameraIntrinsics) -> float:
    """Image-plane angle (rad, +u toward +v) of the direction p0 -> p1 seen by camera C."""
    uv = intrinsics.project(transform_points(inverse(X_WC), np.stack([p0_W, p1_W])))
    d = uv[1] - uv[0]
    return float(np.arctan2(d[1], d[0]))


def _lift_to_plane(u: float, v: float, X_WC: np.ndarray, intrinsics: CameraIntrinsics,
                   height: float) -> np.ndarray | None:
    """Where the pixel's ray meets the horizontal plane z = height (None: it does not)."""
    ray_W = X_WC[:3, :3] @ intrinsics.backproject(u, v, 1.0)
    origin = X_WC[:3, 3]
    if abs(ray_W[2]) < 1e-9:
        return None
    t = (height - origin[2]) / ray_W[2]
    return origin + t * ray_W if t > 0 else None


def _stored_pose(obj: LearnedObject):
    extra = obj.extra or {}
    if not all(k in extra for k in ("X_WO", "X_WC_object", "intrinsics")):
        return None
    w, h, fx, fy, cx, cy = extra["intrinsics"]
    return (np.asarray(extra["X_WO"], float), np.asarray(extra["X_WC_object"], float),
            CameraIntrinsics(int(w), int(h), float(fx), float(fy), float(cx), float(cy)))


def found_object_frame(obj: LearnedObject, points_W: np.ndarray, intrinsics: CameraIntrinsics,
                       X_WC: np.ndarray, rotation: float) -> np.ndarray:
    """X_WO of the found segment, from its depth points in W (see the module docstring); raises
    PerceptionError."""
    stored = _stored_pose(obj)
    if stored is None:
        raise PerceptionError(
            f"the stored object {obj.name!r} lacks its registration pose (X_WO, camera pose, intrinsics)",
            "teach the object again",
        )
    X_WO_reg, X_WC_reg, intrinsics_reg = stored
    X_WC = np.asarray(X_WC, float)
    if len(points_W) < 3:
        raise PerceptionError(
            f"the found segment has {len(points_W)} points with depth: no position for the grasp",
            "check that the depth camera sees the object",
        )
    centroid = points_W.mean(axis=0)
    p0 = X_WO_reg[:3, 3]
    angle = _image_angle(p0, p0 + 0.05 * X_WO_reg[:3, 0], X_WC_reg, intrinsics_reg) + rotation
    c_uv = intrinsics.project(transform_points(inverse(X_WC), centroid[None])[0])
    step = 20.0  # pixels along the turned direction
    q = _lift_to_plane(c_uv[0] + step * np.cos(angle), c_uv[1] + step * np.sin(angle), X_WC,
                       intrinsics, centroid[2])
    if q is None:
        raise PerceptionError("the camera looks along the table: no in-plane direction for the grasp",
                              "look at the table from above")
    x = q - centroid
    x -= (x @ UP_W) * UP_W
    if np.linalg.norm(x) < 1e-9:
        raise PerceptionError("the camera looks along the table: no in-plane direction for the grasp",
                              "look at the table from above")
    x /= np.linalg.norm(x)
    return frame_from_axes(x, np.cross(UP_W, x), UP_W, centroid)


def limit_tilt(X_WG: np.ndarray, max_tilt_deg: float | None) -> np.ndarray:
    """G turned about its closing axis +Y_G (kept, made horizontal) so that its approach +Z_G
    leans at most `max_tilt_deg` from straight down; the origin stays."""
    if max_tilt_deg is None:
        return X_WG
    down = -UP_W
    z = X_WG[:3, 2]
    tilt = np.degrees(np.arccos(np.clip(z @ down, -1.0, 1.0)))
    if tilt <= max_tilt_deg:
        return X_WG
    y = X_WG[:3, 1] - (X_WG[:3, 1] @ UP_W) * UP_W
    y /= np.linalg.norm(y)
    x_down = np.cross(y, down)  # the upright grasp with this closing axis
    # lean back toward the demonstrated approach by the allowed angle, about the closing axis
    lean = z - (z @ y) * y
    lean /= np.linalg.norm(lean)
    t = np.radians(max_tilt_deg)
    side = np.sign(lean @ x_down) or 1.0
    z_new = np.cos(t) * down + side * np.sin(t) * x_down
    x_new = np.cross(y, z_new)
    return frame_from_axes(x_new, y, z_new, X_WG[:3, 3])


def fingertips_W(X_WG: np.ndarray, width: float, gripper: GripperEnvelope) -> np.ndarray:
    """The four outer corners of the two fingertips (4, 3), the gripper open at `width`."""
    y, z, o = X_WG[:3, 1], X_WG[:3, 2], X_WG[:3, 3]
    half = 0.5 * width + gripper.finger_thickness
    tip = o + gripper.tip_z * z
    return np.stack([tip + half * y, tip - half * y, o + half * y, o - half * y])


def plan_grasp(obj: LearnedObject, segment: Segment, depth: np.ndarray, intrinsics: CameraIntrinsics,
               X_WC, rotation: float, config: GraspTransferConfig | None = None,
               robot_mask: np.ndarray | None = None) -> GraspPlan:
    """The gripper pose for `obj` found as `segment` (depth, intrinsics, camera pose X_WC of the
    image it was cut from; rotation: the Matcher's `aligned_rotation`), or a refusal.
    robot_mask: the robot's own pixels in the image (SelfMask's; any other shape: none), never
    in the way."""
    cfg = config or GraspTransferConfig()
    if obj.grasp is None:
        return _refuse(f"no grasp was stored for {obj.name!r}; teach it again")
    X_WC = X_WC.GetAsMatrix4() if hasattr(X_WC, "GetAsMatrix4") else np.asarray(X_WC, float)
    target_W = transform_points(X_WC, segment_points_C(segment, depth, intrinsics))

    def frames(turn: float) -> tuple[np.ndarray, np.ndarray]:  # X_WO, X_WG with the rotation turned
        X_WO = found_object_frame(obj, target_W, intrinsics, X_WC, rotation + turn)
        return X_WO, limit_tilt(transfer_grasp(obj.grasp, X_WO), cfg.max_tilt_deg)

    def fits(X_WG: np.ndarray) -> bool:  # the person's opening could have gone round the object there
        return 0 < width_across(target_W, X_WG, cfg.finger_band) <= obj.grasp.width

    details = {}
    try:
        X_WO, X_WG = frames(0.0)
        # A near-symmetric outline can turn the Matcher's rotation by a quarter or half turn; the
        # person's pinch went round the object, so a grasp whose opening cannot is turned to the
        # first of those that can (none can, e.g. a rim grasp: as transferred).
        if not fits(X_WG):
            for turn in (np.pi / 2, -np.pi / 2, np.pi):
                candidate = frames(turn)
                if fits(candidate[1]):
                    (X_WO, X_WG), details["rotation_turned_deg"] = candidate, float(np.degrees(turn))
                    break
    except PerceptionError as err:
        return _refuse(f"{err.problem} ({err.fix})" if err.fix else err.problem)

    def opening(across: float) -> float:  # how wide the fingers come down around the object
        return min(float(obj.grasp.width), across + 2 * cfg.approach_clearance) if across > 0 else 0.0

    if cfg.clearance is not None:
        exclude = target_mask(segment, depth.shape, cfg.clearance.target_dilation_px)
        if robot_mask is not None and robot_mask.shape == exclude.shape:
            exclude |= robot_mask
        obstacles = obstacle_points_W(depth, intrinsics, X_WC, exclude, cfg.table_z, cfg.clearance)
        clear = clearest_grasp(X_WG, target_W, obstacles, lambda a: opening(a) or float(obj.grasp.width),
                               cfg.gripper, cfg.finger_band, cfg.clearance)
        X_WG = clear.X_WG
        details.update(struck_points=clear.struck, struck_points_taught=clear.struck_taught,
                       clearance_yaw_deg=clear.yaw_deg, clearance_slide_m=clear.slide)
    back = np.eye(4)
    back[2, 3] = -cfg.approach_distance
    X_WPre = X_WG @ back
    base = np.asarray(cfg.base_W, float)
    reach = float(np.linalg.norm(X_WG[:3, 3] - base))
    reach_pre = float(np.linalg.norm(X_WPre[:3, 3] - base))
    lowest = float(fingertips_W(X_WG, obj.grasp.width, cfg.gripper)[:, 2].min())
    details.update(reach_m=reach, pregrasp_reach_m=reach_pre, lowest_fingertip_z=lowest,
                   yaw=float(np.arctan2(X_WO[1, 0], X_WO[0, 0])))
    where = np.round(X_WG[:3, 3], 3).tolist()
    for label, r in (("the grasp", reach), ("the approach pose", reach_pre)):
        if r > cfg.max_reach:
            return _refuse(f"{label} at {where} is {r:.2f} m from the arm's base, beyond its reach "
                           f"of {cfg.max_reach:.2f} m; move {obj.name!r} closer", **details)
        if r < cfg.min_reach:
            return _refuse(f"{label} at {where} is {r:.2f} m from the arm's base, closer than "
                           f"{cfg.min_reach:.2f} m; move {obj.name!r} away from the robot", **details)
    floor = cfg.table_z + cfg.table_margin
    if floor - cfg.max_raise <= lowest < floor:
        raise_by = floor - lowest
        X_WG, X_WPre = X_WG.copy(), X_WPre.copy()
        X_WG[2, 3] += raise_by
        X_WPre[2, 3] += raise_by
        details.update(raised_m=raise_by, lowest_fingertip_z=floor)
        lowest = floor
    if lowest < floor:
        return _refuse(f"the fingers would go {1000 * (floor - lowest):.1f} mm into the table (lowest "
                       f"fingertip at z = {1000 * lowest:.1f} mm, table top + margin at "
                       f"{1000 * floor:.1f} mm); teach {obj.name!r} with a grasp higher up", **details)
    across = width_across(target_W, X_WG, cfg.finger_band)
    details["width_across_m"] = across
    return GraspPlan(True, "", X_WG, X_WPre, X_WO, float(obj.grasp.width), opening(across), across, details)
