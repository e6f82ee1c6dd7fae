"""The single-demo grasp controller (De Coninck et al., Sec. III-C) as a LeafSystem.

SERVO: a Cartesian velocity in the camera's image plane, from the image centre toward the
network's quality peak, magnitude proportional to the distance; a turn about the optical axis
from θ = ½ atan2(sin 2θ, cos 2θ). When both stay below their thresholds, REPLAY moves by the
demonstrated hover -> grasp displacement, CLOSE closes the gripper, LIFT raises the object.
SEARCH: when nothing is above the quality threshold for a moment (the object may be at the
edge of the view, seen from the side, where the network does not know it), the camera sweeps
an outward square spiral at the hover height around where it lost sight; the first sighting
resumes SERVO. A timeout, or a search that ends without a sighting, ends the attempt in
FAILED with a reason; the arm then holds still rather than chasing anything.

Each attempt starts when the `attempt` input changes to a new number, from wherever the arm is.
What the demonstration taught (DemoMotion) arrives on the `motion` input, so a diagram built
before its network is trained gets it once training is done.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from graspdiagram.perception.grasp_net_system import GraspActivation
from graspdiagram.station import ports
from graspdiagram.station.ports import EeCommandMode


class Phase(enum.Enum):
    IDLE = "idle"
    SERVO = "servo"
    SEARCH = "search"
    REPLAY = "replay"
    CLOSE = "close"
    LIFT = "lift"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class ServoConfig:
    period: float = 0.05
    gain_px: float = 0.0004  # m/s per pixel of peak offset
    max_speed: float = 0.06  # m/s in the image plane
    gain_angle: float = 1.2  # rad/s per rad of θ
    max_angular_speed: float = 0.6  # rad/s
    center_tolerance_px: float = 8.0  # converged: peak this close to the image centre ...
    angle_tolerance: float = np.radians(4.0)  # ... and θ this small ...
    settle_frames: int = 3  # ... on average over this many consecutive new frames, each
    # of them within this many times the tolerances (the peak of an elongated object can
    # hop between neighbouring 16 px cells from frame to frame; the mean stays put)
    settle_spread: float = 2.5
    quality_threshold: float = 0.5  # below: no object seen
    lost_after: float = 0.5  # s without an object -> SEARCH
    # The search spiral: square rings `search_step` apart around where sight was lost, swept
    # at `search_speed` in the hover plane, at most `max_searches` times per attempt; after
    # that (or with search_rings = 0) a loss is FAILED("lost object").
    search_step: float = 0.05  # m
    search_rings: int = 2
    search_speed: float = 0.08  # m/s
    search_gain: float = 2.0  # 1/s, pulls the camera back onto the spiral
    max_searches: int = 2
    servo_timeout: float = 15.0  # s
    replay_timeout: float = 6.0  # s
    close_time: float = 1.2  # s
    lift_height: float = 0.10  # m
    lift_time: float = 2.0  # s (reach plus a short hold)
    position_tolerance: float = 0.003  # m, "reached" for pose moves


@dataclass(frozen=True)
class DemoMotion:
    """What the demonstration taught the controller beyond the image."""

    X_HoverGrasp: np.ndarray  # (4, 4) grasp pose G_grasp in the hover pose G_hover
    grasp_width: float  # commanded width when closing (m)
    grasp_force: float  # N
    open_width: float  # m, while approaching
    # Where the trained network places the object in the demonstration's own hover frame (and
    # the angle it reads there). The servo drives the peak to this point rather than to the
    # image centre, which cancels the network's own bias (cells are 16 px apart). None: centre.
    target_uv: tuple[float, float] | None = None
    target_angle: float = 0.0


NO_MOTION = DemoMotion(X_HoverGrasp=np.eye(4), grasp_width=0.0, grasp_force=0.0, open_width=0.0)


@dataclass
class ServoStatus:
    phase: Phase = Phase.IDLE
    reason: str = ""
    attempt: int = -1
    phase_start: float = 0.0
    attempt_start: float = 0.0
    recent: tuple = ()  # (error u, error v, angle error) of the last settle_frames frames
    last_frame_time: float = -1.0
    last_seen: float = 0.0
    target: RigidTransform | None = None  # pose command in REPLAY / LIFT
    converged_at: float | None = None
    search_path: np.ndarray | None = None  # (n, 2) world xy of the camera's spiral
    searches: int = 0
    X_WG_converged: RigidTransform | None = None
    history: list = field(default_factory=list)  # (time, phase) transitions


class SingleDemoServo(LeafSystem):
    """Inputs: activation, ee_pose, camera_pose, attempt (int), motion (DemoMotion).
    Outputs: ee_twist_command, ee_pose_command, ee_command_mode, gripper_command, status."""

    def __init__(self, image_size: tuple[int, int], config: ServoConfig = ServoConfig()):
        super().__init__()
        self._config = config
        width, height = image_size
        self._center_uv = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
        self._motion = self.DeclareAbstractInputPort("motion", AbstractValue.Make(NO_MOTION))
        self._activation = self.DeclareAbstractInputPort("activation", AbstractValue.Make(GraspActivation()))
        self._ee_pose = self.DeclareAbstractInputPort(ports.EE_POSE, AbstractValue.Make(RigidTransform()))
        self._camera_pose = self.DeclareAbstractInputPort(ports.CAMERA_POSE, AbstractValue.Make(RigidTransform()))
        self._attempt = self.DeclareAbstractInputPort("attempt", AbstractValue.Make(-1))
        self._status = self.DeclareAbstractState(AbstractValue.Make(ServoStatus()))
        self._twist = self.DeclareDiscreteState(6)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period, 0.0, self._update)
        # Outputs depend on the state (the pose command also on ee_pose, the gripper on the
        # motion), never on `attempt` or the images: no algebraic loop through a supervisor.
        state = {self.all_state_ticket()}
        self.DeclareVectorOutputPort(ports.EE_TWIST_COMMAND, 6, self._calc_twist, state)
        self.DeclareAbstractOutputPort(
            ports.EE_POSE_COMMAND, lambda: AbstractValue.Make(RigidTransform()), self._calc_pose,
            state | {self.input_port_ticket(self._ee_pose.get_index())},
        )
        self.DeclareAbstractOutputPort(
            ports.EE_COMMAND_MODE, lambda: AbstractValue.Make(EeCommandMode.HOLD), self._calc_mode, state
        )
        self.DeclareVectorOutputPort(ports.GRIPPER_COMMAND, 2, self._calc_gripper,
                                     state | {self.input_port_ticket(self._motion.get_index())})
        self.DeclareStateOutputPort("status", self._status)

    # -- the state machine ---------------------------------------------------------------
    def _update(self, context, state):
        cfg, t = self._config, context.get_time()
        status: ServoStatus = replace(context.get_abstract_state(int(self._status)).get_value())
        twist = np.zeros(6)
        attempt = int(self._attempt.Eval(context)) if self._attempt.HasValue(context) else -1
        X_WG = self._ee_pose.Eval(context)

        def go(phase: Phase, reason: str = ""):
            status.phase, status.reason, status.phase_start = phase, reason, t
            status.history = status.history + [(t, phase.value)]

        if attempt != status.attempt and attempt >= 0:
            status = ServoStatus(attempt=attempt, attempt_start=t, last_seen=t)
            go(Phase.SERVO)
        elapsed = t - status.phase_start
        if status.phase == Phase.SERVO:
            twist = self._servo_step(context, status, t, go)
        elif status.phase == Phase.SEARCH:
            twist = self._search_step(context, status, t, go)
        elif status.phase == Phase.REPLAY:
            if self._reached(X_WG, status.target) or elapsed > cfg.replay_timeout:
                go(Phase.CLOSE)
        elif status.phase == Phase.CLOSE and elapsed >= cfg.close_time:
            lifted = RigidTransform(X_WG.rotation(), X_WG.translation() + [0.0, 0.0, cfg.lift_height])
            status.target = lifted
            go(Phase.LIFT)
        elif status.phase == Phase.LIFT and elapsed >= cfg.lift_time and self._reached(X_WG, status.target, 0.01):
            go(Phase.DONE)
        if status.phase not in (Phase.SERVO, Phase.SEARCH):
            twist = np.zeros(6)
        state.get_mutable_abstract_state(int(self._status)).set_value(status)
        state.get_mutable_discrete_state(int(self._twist)).set_value(twist)

    def _servo_step(self, context, status: ServoStatus, t: float, go) -> np.ndarray:
        cfg = self._config
        activation: GraspActivation = self._activation.Eval(context)
        if t - status.phase_start > cfg.servo_timeout:
            go(Phase.FAILED, f"servo timeout after {cfg.servo_timeout:.0f} s")
            return np.zeros(6)
        seen = activation.valid and activation.peak_quality >= cfg.quality_threshold
        if not seen:
            if t - status.last_seen > cfg.lost_after:
                if cfg.search_rings > 0 and status.searches < cfg.max_searches:
                    status.searches += 1
                    status.recent = ()  # what was seen before the search does not count after it
                    status.search_path = search_spiral(self._camera_pose.Eval(context).translation()[:2], cfg)
                    go(Phase.SEARCH)
                else:
                    go(Phase.FAILED, self._lost_reason(status))
            return np.zeros(6)
        status.last_seen = t
        demo: DemoMotion = self._motion.Eval(context)
        target_uv = np.array(demo.target_uv) if demo.target_uv is not None else self._center_uv
        error_px = activation.peak_uv - target_uv
        angle = grasp_angle_difference(activation.angle, demo.target_angle)
        if activation.frame_time != status.last_frame_time:
            status.recent = (status.recent + ((error_px[0], error_px[1], angle),))[-cfg.settle_frames:]
        status.last_frame_time = activation.frame_time
        if is_settled(status.recent, cfg):
            X_WG = self._ee_pose.Eval(context)
            status.X_WG_converged = RigidTransform(X_WG)  # Eval hands out the cache itself
            status.converged_at = t
            status.target = X_WG.multiply(RigidTransform(demo.X_HoverGrasp))
            go(Phase.REPLAY)
            return np.zeros(6)
        return self._twist_toward(context, error_px, angle)

    def _lost_reason(self, status: ServoStatus) -> str:
        cfg = self._config
        reason = f"lost object: no grasp quality above {cfg.quality_threshold}"
        if status.searches:
            radius = cfg.search_rings * cfg.search_step
            return f"{reason} after {status.searches} search(es) within {100 * radius:.0f} cm"
        return f"{reason} for {cfg.lost_after:.1f} s"

    def _search_step(self, context, status: ServoStatus, t: float, go) -> np.ndarray:
        """Follow the spiral at search_speed; back to SERVO on the first sighting."""
        cfg = self._config
        activation: GraspActivation = self._activation.Eval(context)
        if activation.valid and activation.peak_quality >= cfg.quality_threshold and activation.frame_time > status.phase_start:
            status.last_seen = t
            go(Phase.SERVO)
            return np.zeros(6)
        along = point_along(status.search_path, cfg.search_speed * (t - status.phase_start))
        if along is None:  # the spiral is done
            go(Phase.FAILED, self._lost_reason(status))
            return np.zeros(6)
        point, direction = along
        X_WC = self._camera_pose.Eval(context)
        v_xy = cfg.search_speed * direction + cfg.search_gain * (point - X_WC.translation()[:2])
        speed = np.linalg.norm(v_xy)
        if speed > 2.0 * cfg.search_speed:
            v_xy *= 2.0 * cfg.search_speed / speed
        return np.array([0.0, 0.0, 0.0, v_xy[0], v_xy[1], 0.0])  # pure translation: G moves as C

    def _twist_toward(self, context, error_px: np.ndarray, angle: float) -> np.ndarray:
        """Spatial velocity of G (about G's origin, in W) that moves the camera in its image
        plane toward the peak and turns it about its optical axis by -θ."""
        cfg = self._config
        X_WC = self._camera_pose.Eval(context)
        X_WG = self._ee_pose.Eval(context)
        R_WC = X_WC.rotation().matrix()
        v_C = cfg.gain_px * np.array([error_px[0], error_px[1], 0.0])
        speed = np.linalg.norm(v_C)
        if speed > cfg.max_speed:
            v_C *= cfg.max_speed / speed
        w_z = float(np.clip(-cfg.gain_angle * angle, -cfg.max_angular_speed, cfg.max_angular_speed))
        w_W = R_WC @ np.array([0.0, 0.0, w_z])
        v_W = R_WC @ v_C
        v_W[2] = 0.0  # stay at the hover height
        # The camera's origin should move at v_W; G's origin then moves at v_W + w x (p_G - p_C).
        v_G = v_W + np.cross(w_W, X_WG.translation() - X_WC.translation())
        return np.concatenate([w_W, v_G])

    def _reached(self, X_WG: RigidTransform, target: RigidTransform | None, tol: float | None = None) -> bool:
        tol = self._config.position_tolerance if tol is None else tol
        return target is not None and np.linalg.norm(X_WG.translation() - target.translation()) < tol

    # -- outputs ---------------------------------------------------------------------------
    def _status_value(self, context) -> ServoStatus:
        return context.get_abstract_state(int(self._status)).get_value()

    def _calc_twist(self, context, output):
        output.SetFromVector(context.get_discrete_state(int(self._twist)).get_value())

    def _calc_pose(self, context, output):
        status = self._status_value(context)
        output.set_value(status.target if status.target is not None else self._ee_pose.Eval(context))

    def _calc_mode(self, context, output):
        phase = self._status_value(context).phase
        if phase in (Phase.SERVO, Phase.SEARCH):
            output.set_value(EeCommandMode.TWIST)
        elif phase in (Phase.REPLAY, Phase.CLOSE, Phase.LIFT, Phase.DONE) and self._status_value(context).target is not None:
            output.set_value(EeCommandMode.POSE)
        else:
            output.set_value(EeCommandMode.HOLD)

    def _calc_gripper(self, context, output):
        phase = self._status_value(context).phase
        closing = phase in (Phase.CLOSE, Phase.LIFT, Phase.DONE)
        demo: DemoMotion = self._motion.Eval(context)
        width = demo.grasp_width if closing else demo.open_width
        output.SetFromVector([width, demo.grasp_force])


def search_spiral(origin_xy: np.ndarray, config: ServoConfig) -> np.ndarray:
    """(n, 2) world xy: from `origin_xy` out to square rings of half-side step, 2 step, ...,
    each walked once round (corners and edge midpoints), ending where the next ring starts."""
    points = [np.asarray(origin_xy, float)]
    unit = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0)]
    for ring in range(1, config.search_rings + 1):
        d = ring * config.search_step
        points += [origin_xy + d * np.array(u, float) for u in unit]
    return np.array(points)


def point_along(path: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The point at arc length s along the polyline and the unit direction there; None past
    its end."""
    for a, b in zip(path[:-1], path[1:]):
        seg = float(np.linalg.norm(b - a))
        if seg > 0 and s < seg:
            return a + (b - a) * (s / seg), (b - a) / seg
        s -= seg
    return None


def grasp_angle_difference(angle: float, reference: float) -> float:
    """angle - reference for a two-finger grasp, which is the same turned by π: in [-π/2, π/2).
    (Unwrapped, a reading of -137° against a demonstrated 0° would turn the wrist the long way
    while +43° means the same grasp.)"""
    return float((angle - reference + np.pi / 2) % np.pi - np.pi / 2)


def is_settled(recent: tuple, config: ServoConfig) -> bool:
    """Converged: over the last settle_frames frames, the mean image error and the mean angle
    error are within tolerance, and no single frame strays beyond settle_spread times them."""
    if len(recent) < config.settle_frames:
        return False
    errors = np.array(recent[-config.settle_frames:], float)
    pixels, angles = np.linalg.norm(errors[:, :2], axis=1), np.abs(errors[:, 2])
    return bool(np.linalg.norm(errors[:, :2].mean(axis=0)) < config.center_tolerance_px
                and abs(errors[:, 2].mean()) < config.angle_tolerance
                and pixels.max() < config.settle_spread * config.center_tolerance_px
                and angles.max() < config.settle_spread * config.angle_tolerance)
