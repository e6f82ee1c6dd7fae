"""The simulated person: adds the hand model to a plant and poses it to pinch an object.

The pinch is planned from the object (its card's reference grasp for shipped objects, or its
surface points for any other): the thumb and index tips go to the object's two sides along
the closing axis, one fingertip radius off the surface. Inverse kinematics (hand alone, palm
fixed) finds finger joint angles whose tips are that far apart, near a natural pinch posture;
the palm is then placed so those tips land on the targets with the palm behind them along the
approach direction. The hand is posed kinematically (welded or free body state), not simulated
in force: it is there to be seen by the camera and tracked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

from graspdiagram.errors import PerceptionError
from graspdiagram.geometry import inverse
from graspdiagram.paths import model_file
from graspdiagram.perception.hands import hand_model
from graspdiagram.perception.hands.pinch import pinch_frame
from graspdiagram.station.objects import object_info

HAND_MODEL = "hand/hand.sdf"

# A relaxed pinch: index and thumb meet in front of the palm, the other fingers curled.
NOMINAL_PINCH = {
    "thumb_cmc_abd_joint": 0.7,
    "thumb_cmc_opp_joint": 0.35,
    "thumb_mcp_joint": 0.25,
    "thumb_ip_joint": 0.2,
    "index_mcp_joint": 0.55,
    "index_pip_joint": 0.55,
    "index_dip_joint": 0.3,
}
CURLED = {"mcp": 1.25, "pip": 1.45, "dip": 0.9}


def hand_model_path():
    return model_file(HAND_MODEL)


def add_hand(plant, name: str = "hand", X_WH=None):
    """Adds the hand (model instance `name`); welds its palm at X_WH when given (else free)."""
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    (instance,) = parser.AddModels(str(hand_model_path()))
    if plant.GetModelInstanceName(instance) != name:
        plant.RenameModelInstance(instance, name)
    if X_WH is not None:
        X = X_WH if isinstance(X_WH, RigidTransform) else RigidTransform(np.asarray(X_WH))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(hand_model.PALM, instance), X)
    return instance


def hand_keypoints_W(plant, context, instance) -> np.ndarray:
    """(21, 3) world positions of the hand's key-point frames, MediaPipe order."""
    return np.array(
        [
            plant.GetFrameByName(name, instance).CalcPoseInWorld(context).translation()
            for name in hand_model.KEYPOINT_NAMES
        ]
    )


@dataclass
class HandPose:
    X_WH: np.ndarray  # (4, 4) palm (wrist frame) in world
    joints: dict[str, float] = field(default_factory=dict)


def set_hand_pose(plant, context, instance, pose: HandPose) -> None:
    palm = plant.GetBodyByName(hand_model.PALM, instance)
    if palm.is_floating_base_body():
        plant.SetFreeBodyPose(context, palm, RigidTransform(pose.X_WH))
    for name, value in pose.joints.items():
        plant.GetJointByName(name, instance).set_angle(context, float(value))


@dataclass
class PinchTarget:
    """Where the simulated person puts thumb and index tips, and the approach direction."""

    thumb_W: np.ndarray
    index_W: np.ndarray
    approach_W: np.ndarray  # unit, from the palm toward the pinch


@dataclass
class PinchConfig:
    tilt_deg: float = 25.0  # approach tilted from straight down toward `tilt_toward`
    clearance: float = 0.001  # gap between fingertip surface and object (metres)


def pinch_target_from_grasp(X_WG: np.ndarray, width: float, tilt_toward=None,
                            config: PinchConfig | None = None) -> PinchTarget:
    """Thumb and index tips on either side of a grasp frame G (+Y_G closing, +Z_G approach)."""
    cfg = config or PinchConfig()
    X_WG = np.asarray(X_WG, float)
    y, z = X_WG[:3, 1], X_WG[:3, 2]
    centre = X_WG[:3, 3]
    if tilt_toward is not None and cfg.tilt_deg > 0:
        # Rotate the approach about the closing axis so that the palm leans toward the point.
        lean = np.asarray(tilt_toward, float) - centre
        lean -= (lean @ y) * y
        lean -= (lean @ z) * z
        if np.linalg.norm(lean) > 1e-6:
            lean /= np.linalg.norm(lean)
            t = np.radians(cfg.tilt_deg)
            z = np.cos(t) * z - np.sin(t) * lean  # palm = centre - d z moves toward the point
    half = 0.5 * width + hand_model.TIP_RADIUS["index"] + cfg.clearance
    half_t = 0.5 * width + hand_model.TIP_RADIUS["thumb"] + cfg.clearance
    return PinchTarget(centre - half_t * y, centre + half * y, z / np.linalg.norm(z))


def pinch_target_for_object(name_or_path, X_WO, tilt_toward=None,
                            config: PinchConfig | None = None) -> PinchTarget:
    """The pinch a person would use on a shipped object (its card's reference grasp)."""
    info = object_info(name_or_path)
    X_OG = info.X_OG_reference()
    if X_OG is None or info.card.reference_grasp is None:
        raise PerceptionError(
            f"object {info.name} has no reference grasp for the simulated person",
            "give the pinch yourself with pinch_target_from_points (object surface points)",
        )
    X = X_WO.GetAsMatrix4() if hasattr(X_WO, "GetAsMatrix4") else np.asarray(X_WO, float)
    return pinch_target_from_grasp(X @ X_OG, info.card.reference_grasp.width, tilt_toward, config)


def pinch_target_from_points(points_W: np.ndarray, tilt_toward=None,
                             config: PinchConfig | None = None, lower: float = 0.0,
                             bottom_z: float | None = None) -> PinchTarget:
    """A top-down pinch across the narrow side of any object, from its surface points: near its
    top, or `lower` (a fraction of its height, from the points or down to `bottom_z` where the
    object's foot is known) further down: a tall object's top is too near a camera above it for
    the hand to be seen there."""
    pts = np.asarray(points_W, float)
    if len(pts) < 10:
        raise PerceptionError("too few object points to plan a pinch", "render the object in view")
    top = np.percentile(pts[:, 2], 95)
    height = top - (pts[:, 2].min() if bottom_z is None else min(bottom_z, pts[:, 2].min()))
    z_pinch = top - max(min(0.015, 0.4 * height), lower * height)
    centre_xy = pts[:, :2].mean(axis=0)
    cov = np.cov((pts[:, :2] - centre_xy).T)
    _, vecs = np.linalg.eigh(cov)
    minor = np.append(vecs[:, 0], 0.0)  # close across the narrow side
    near = pts[np.abs(pts[:, 2] - z_pinch) < 0.01]
    near = near if len(near) >= 5 else pts
    s = (near[:, :2] - centre_xy) @ minor[:2]
    width = float(s.max() - s.min())
    centre = np.array([centre_xy[0], centre_xy[1], z_pinch])
    X = np.eye(4)
    z = np.array([0.0, 0.0, -1.0])
    X[:3, :3] = np.column_stack([np.cross(minor, z), minor, z])
    X[:3, 3] = centre
    return pinch_target_from_grasp(X, width, tilt_toward, config)


class PinchPoser:
    """Finds a hand pose whose thumb and index tips land on a PinchTarget."""

    def __init__(self):
        self.plant = MultibodyPlant(0.0)
        self.instance = add_hand(self.plant, X_WH=RigidTransform())
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.names = hand_model.joint_names()
        self._cache: dict[int, tuple[dict, np.ndarray]] = {}

    def _nominal(self) -> dict[str, float]:
        q = dict(NOMINAL_PINCH)
        for f in ("middle", "ring", "pinky"):
            for j, v in CURLED.items():
                q[f"{f}_{j}_joint"] = v
        return q

    def joints_for_distance(self, distance: float) -> tuple[dict[str, float], np.ndarray]:
        """Joint angles with the tips `distance` apart, and the 21 key points in H."""
        key = int(round(distance * 2000))  # half-millimetre bins
        if key in self._cache:
            return self._cache[key]
        plant, inst = self.plant, self.instance
        ik = InverseKinematics(plant, with_joint_limits=True)
        q = ik.q()
        nominal = self._nominal()
        q0 = plant.GetPositions(self.context).copy()
        for name, value in nominal.items():
            j = plant.GetJointByName(name, inst)
            q0[j.position_start()] = value
        fixed = [n for n in self.names if n not in NOMINAL_PINCH]
        for name in fixed:
            i = plant.GetJointByName(name, inst).position_start()
            ik.prog().AddBoundingBoxConstraint(q0[i], q0[i], q[i])
        thumb = plant.GetFrameByName("thumb_tip", inst)
        index = plant.GetFrameByName("index_tip", inst)
        ik.AddPointToPointDistanceConstraint(thumb, np.zeros(3), index, np.zeros(3), distance, distance)
        ik.prog().AddQuadraticErrorCost(np.eye(len(q0)), q0, q)
        result = Solve(ik.prog(), q0)
        if not result.is_success():
            raise PerceptionError(
                f"the simulated hand cannot pinch {distance * 1000:.0f} mm wide",
                "pinch an object between about 5 and 110 mm wide",
            )
        q_sol = result.GetSolution(q)
        plant.SetPositions(self.context, q_sol)
        joints = {n: float(plant.GetJointByName(n, inst).get_angle(self.context)) for n in self.names}
        keypoints_H = hand_keypoints_W(plant, self.context, inst)
        self._cache[key] = (joints, keypoints_H)
        return joints, keypoints_H

    def pose_for(self, target: PinchTarget) -> HandPose:
        distance = float(np.linalg.norm(target.index_W - target.thumb_W))
        joints, keypoints_H = self.joints_for_distance(distance)
        X_HG, _ = pinch_frame(keypoints_H)
        # The desired G in world: same construction as pinch_frame, from the targets.
        y = (target.index_W - target.thumb_W) / distance
        z = target.approach_W - (target.approach_W @ y) * y
        z /= np.linalg.norm(z)
        X_WG = np.eye(4)
        X_WG[:3, :3] = np.column_stack([np.cross(y, z), y, z])
        X_WG[:3, 3] = 0.5 * (target.index_W + target.thumb_W)
        return HandPose(X_WH=X_WG @ inverse(X_HG), joints=joints)


@lru_cache(maxsize=1)
def default_poser() -> PinchPoser:
    return PinchPoser()
