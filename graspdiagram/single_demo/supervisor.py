"""The single-demo supervisor (seed 001): demonstrate once, train in the background, then grasp
attempt after attempt, as a Drake LeafSystem state machine in one long-lived diagram.

    waiting for a demonstration
      -- Demonstrate(script) --> demonstrate: the kinesthetic operator's motion, played as timed
         end-effector waypoints; the hover frame is taken at the end of the "frame" segment,
         the grasp pose read at the end of the "close" segment
         (or -- Learn(demonstration) -->, for one recorded elsewhere)
      --> train: asked on `train_request`, the trainer trains on its worker thread while the
          diagram keeps running (graspdiagram/offload.py); the network it answers with on
          `train_result` goes out on `model`, which the GraspNetSystem reads (swapped in, not rebuilt)
      --> return to the start pose (gripper open) --> ready
      -- Attempt() --> attempt k: the servo drives the station (its `attempt` input gets k);
         the AttemptMonitor judges it --> return --> ready ...

Requests come through an Inbox (the world outside the simulation: a scripted operator, a
bench, a person). A request that does not fit the phase (an attempt before any network, a
demonstration while busy) is refused with a message on `status`, never dropped silently; so is
a network whose validation accuracy is below `min_accuracy` (it would chase noise).

Inputs: ee_pose, color_image (the hover frame), servo_status, results (the
monitor's), train_result (WorkResult of a TrainedNet), and the servo's servo_ee_pose_command,
servo_ee_twist_command, servo_ee_command_mode, servo_gripper_command.
Outputs: the station's ee_pose_command, ee_twist_command, ee_command_mode, gripper_command
(from the script, the servo or the return move by phase); the servo's attempt and motion;
train_request (WorkRequest of a Demonstration, or None); model (the TrainedNet in use, or
None); status (SupervisorStatus). One log line (logger "graspdiagram.single_demo") per
transition.
"""

from __future__ import annotations

import enum
import logging
import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from graspdiagram.control.servo import NO_MOTION, DemoMotion, ServoStatus
from graspdiagram.control.waypoints import Waypoint, segment_end, waypoint_at
from graspdiagram.inbox import Inbox
from graspdiagram.offload import WorkRequest, WorkResult, WorkStatus
from graspdiagram.single_demo.pipeline import demo_motion, hover_pose_over
from graspdiagram.single_demo.trainer import TrainedNet
from graspdiagram.station import ports
from graspdiagram.station.ports import EeCommandMode
from graspdiagram.values import Demonstration

LOG = logging.getLogger("graspdiagram.single_demo")


@dataclass(frozen=True)
class Demonstrate:
    """Demonstrate `object_name`: the operator moves the gripper along `script` (in
    simulation a scripted operator; its "frame" and "close" segments must exist)."""

    object_name: str
    script: tuple[Waypoint, ...]
    operator: str = "scripted"
    train: bool = True  # False: only record it (e.g. as another object's negatives)
    frame_label: str = "frame"  # still over the object: the hover frame is taken at its end
    grasp_label: str = "close"  # closed on the object: the grasp pose is read at its end


@dataclass(frozen=True)
class Learn:
    """Train on a demonstration recorded elsewhere (the meshcat operator's, or one from the store)."""

    demonstration: Demonstration


@dataclass(frozen=True)
class Attempt:
    """Grasp the demonstrated object from the start pose, wherever it now lies."""


class Phase(enum.Enum):
    WAIT_DEMO = "waiting for a demonstration"
    DEMONSTRATE = "demonstrate"
    TRAIN = "train"
    RETURN = "return to the start pose"
    READY = "ready"
    ATTEMPT = "attempt"


@dataclass(frozen=True)
class SupervisorConfig:
    period: float = 0.05  # s between decisions
    start_xy: tuple[float, float] = (0.49, 0.0)  # where the camera looks from the start pose
    open_time: float = 0.6  # s the gripper opens before the arm moves back
    reached_tolerance: float = 0.003  # m and ...
    reached_angle: float = np.radians(1.0)  # ... rad: at the start pose
    dwell: float = 0.3  # s still at the start pose before an attempt may start
    return_timeout: float = 10.0  # s
    min_accuracy: float = 0.9  # validation accuracy a network needs to be used


@dataclass(frozen=True)
class SupervisorStatus:
    phase: Phase = Phase.WAIT_DEMO
    phase_start: float = 0.0
    requests: int = 0  # requests taken from the inbox (each one started or refused)
    refusals: int = 0  # of these, refused (message says why)
    message: str = ""  # the answer to the last request, or why the last phase ended badly
    demonstration: Demonstration | None = None  # the last one recorded
    demonstrating: Demonstrate | None = None  # the one being recorded, and what it took so far:
    hover: tuple[np.ndarray, np.ndarray] | None = None  # (hover frame, X_WHover)
    grasp: np.ndarray | None = None  # X_WGrasp
    X_WStart: RigidTransform | None = None
    training: dict | None = None  # the training record, once trained
    train_request: WorkRequest | None = None  # the training asked for (TRAIN)
    model: TrainedNet | None = None  # the network the GraspNetSystem runs
    motion: DemoMotion = NO_MOTION
    attempt: int = -1  # the number last handed to the servo
    reached_at: float | None = None  # when the arm came to the start pose (RETURN)
    history: tuple = ()  # (time, phase) transitions

    @property
    def busy(self) -> bool:
        return self.phase in (Phase.DEMONSTRATE, Phase.TRAIN, Phase.RETURN, Phase.ATTEMPT)

    def __deepcopy__(self, memo):
        return self  # replaced, never mutated (the hover frame and the net are shared, not copied)


class SingleDemoSupervisor(LeafSystem):
    def __init__(self, inbox: Inbox, arm: str, X_GC: RigidTransform,
                 open_width: float, grasp_force: float, config: SupervisorConfig = SupervisorConfig()):
        """X_GC: the wrist camera in the grasp frame (where the start pose puts the camera);
        open_width, grasp_force: the gripper command outside attempts."""
        super().__init__()
        self.inbox = inbox
        self._arm, self._X_GC, self._config = arm, X_GC, config
        self._open = np.array([open_width, grasp_force])
        self._ee_pose = self.DeclareAbstractInputPort(ports.EE_POSE, AbstractValue.Make(RigidTransform()))
        self._image = self.DeclareAbstractInputPort(ports.COLOR_IMAGE, AbstractValue.Make(ImageRgba8U()))
        self._servo_status = self.DeclareAbstractInputPort("servo_status", AbstractValue.Make(ServoStatus()))
        self._results = self.DeclareAbstractInputPort("results", AbstractValue.Make(()))
        self._trained = self.DeclareAbstractInputPort("train_result", AbstractValue.Make(WorkResult()))
        self._servo_pose = self.DeclareAbstractInputPort("servo_" + ports.EE_POSE_COMMAND,
                                                         AbstractValue.Make(RigidTransform()))
        self._servo_twist = self.DeclareVectorInputPort("servo_" + ports.EE_TWIST_COMMAND, 6)
        self._servo_mode = self.DeclareAbstractInputPort("servo_" + ports.EE_COMMAND_MODE,
                                                         AbstractValue.Make(EeCommandMode.HOLD))
        self._servo_gripper = self.DeclareVectorInputPort("servo_" + ports.GRIPPER_COMMAND, 2)
        self._state = self.DeclareAbstractState(AbstractValue.Make(SupervisorStatus()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period, 0.0, self._update)
        # Station commands pass the servo's through during an attempt and follow the script by
        # time during a demonstration; the servo's inputs and the status read the state alone,
        # so there is no algebraic loop through the servo.
        own = {self.abstract_state_ticket(self._state)}
        routed = own | {self.time_ticket(), self.input_port_ticket(self._ee_pose.get_index()),
                        self.input_port_ticket(self._servo_status.get_index())}

        def through(port):
            return routed | {self.input_port_ticket(port.get_index())}

        self.DeclareAbstractOutputPort(ports.EE_POSE_COMMAND, lambda: AbstractValue.Make(RigidTransform()),
                                       self._calc_pose, through(self._servo_pose))
        self.DeclareVectorOutputPort(ports.EE_TWIST_COMMAND, 6, self._calc_twist, through(self._servo_twist))
        self.DeclareAbstractOutputPort(ports.EE_COMMAND_MODE, lambda: AbstractValue.Make(EeCommandMode.HOLD),
                                       self._calc_mode, through(self._servo_mode))
        self.DeclareVectorOutputPort(ports.GRIPPER_COMMAND, 2, self._calc_gripper, through(self._servo_gripper))
        self.DeclareAbstractOutputPort("attempt", lambda: AbstractValue.Make(-1),
                                       lambda c, v: v.set_value(self.status(c).attempt), own)
        self.DeclareAbstractOutputPort("motion", lambda: AbstractValue.Make(NO_MOTION),
                                       lambda c, v: v.set_value(self.status(c).motion), own)
        self.DeclareAbstractOutputPort("train_request", lambda: AbstractValue.Make(None),
                                       lambda c, v: v.set_value(self.status(c).train_request), own)
        self.DeclareAbstractOutputPort("model", lambda: AbstractValue.Make(None),
                                       lambda c, v: v.set_value(self.status(c).model), own)
        self.DeclareStateOutputPort("status", self._state)

    def status(self, context) -> SupervisorStatus:
        return context.get_abstract_state(int(self._state)).get_value()

    # -- the state machine -----------------------------------------------------------------
    def _go(self, s: SupervisorStatus, phase: Phase, t: float, message: str | None = None, **changes) -> SupervisorStatus:
        LOG.info("t=%.2f %s -> %s%s", t, s.phase.value, phase.value, f": {message}" if message else "")
        return replace(s, phase=phase, phase_start=t, history=s.history + ((t, phase.value),),
                       message=s.message if message is None else message, **changes)

    def _update(self, context, state) -> None:
        t = context.get_time()
        s = self.status(context)
        request = self.inbox.take()
        if request is not None:
            s = self._answer(context, s, request, t)
        elif s.phase == Phase.DEMONSTRATE:
            s = self._demonstrate(context, s, t)
        elif s.phase == Phase.TRAIN:
            s = self._train(context, s, t)
        elif s.phase == Phase.RETURN:
            s = self._return(context, s, t)
        elif s.phase == Phase.ATTEMPT:
            results = self._results.Eval(context)  # the monitor's verdicts, one per ended attempt
            if results and results[-1].attempt == s.attempt:
                verdict = results[-1].as_dict()
                s = self._go(s, Phase.RETURN, t, f"attempt {s.attempt}: "
                             + ("lifted and held" if verdict["success"] else verdict["reason"]),
                             reached_at=None)
        state.get_mutable_abstract_state(int(self._state)).set_value(s)

    def _answer(self, context, s: SupervisorStatus, request, t: float) -> SupervisorStatus:
        s = replace(s, requests=s.requests + 1)
        if isinstance(request, Demonstrate):
            if s.busy:
                return self._refuse(s, f"cannot demonstrate now: busy ({s.phase.value})")
            try:
                segment_end(list(request.script), request.frame_label)
                segment_end(list(request.script), request.grasp_label)
            except KeyError as missing:
                return self._refuse(s, f"the demonstration script has no '{missing.args[0]}' segment")
            return self._go(s, Phase.DEMONSTRATE, t, f"demonstrating '{request.object_name}'",
                            demonstrating=request, hover=None, grasp=None)
        if isinstance(request, Learn):
            if s.busy:
                return self._refuse(s, f"cannot learn now: busy ({s.phase.value})")
            return self._start_training(s, request.demonstration, t)
        if isinstance(request, Attempt):
            if s.phase != Phase.READY:
                why = ("no trained network: demonstrate first" if s.phase == Phase.WAIT_DEMO
                       else f"busy ({s.phase.value})")
                return self._refuse(s, f"cannot attempt now: {why}")
            return self._go(s, Phase.ATTEMPT, t, f"attempt {s.attempt + 1}", attempt=s.attempt + 1)
        return self._refuse(s, f"unknown request {type(request).__name__}: send Demonstrate, Learn or Attempt")

    @staticmethod
    def _refuse(s: SupervisorStatus, message: str) -> SupervisorStatus:
        LOG.info("refused: %s", message)
        return replace(s, message=message, refusals=s.refusals + 1)

    def _demonstrate(self, context, s: SupervisorStatus, t: float) -> SupervisorStatus:
        """Takes the hover frame and the grasp pose at the ends of their segments (within the
        last period of each, while the arm is still there); when the script ends, starts training."""
        request, elapsed, period = s.demonstrating, t - s.phase_start, self._config.period
        script = list(request.script)
        if s.hover is None and elapsed >= segment_end(script, request.frame_label) - period - 1e-9:
            frame = self._image.Eval(context).data[:, :, :3].copy()  # Eval hands out the cache
            s = replace(s, hover=(frame, self._ee_pose.Eval(context).GetAsMatrix4()))
        grasp_end = segment_end(script, request.grasp_label)
        if s.grasp is None and elapsed >= grasp_end - period - 1e-9:
            s = replace(s, grasp=self._ee_pose.Eval(context).GetAsMatrix4())
        if elapsed < sum(w.duration for w in script):
            return s
        frame, X_WHover_matrix = s.hover
        X_WHover = RigidTransform(X_WHover_matrix)
        closing = waypoint_at(script, grasp_end - 1e-6)
        camera_height = float(X_WHover.multiply(self._X_GC).translation()[2])
        demo = Demonstration(object_name=request.object_name, arm=self._arm, X_WHover=X_WHover_matrix,
                             X_WGrasp=s.grasp, gripper_width=closing.gripper_width,
                             gripper_force=closing.gripper_force, hover_rgb=frame, recorded_at=time.time(),
                             extra={"operator": request.operator, "hover_camera_height": camera_height})
        if not request.train:
            return self._go(s, Phase.WAIT_DEMO, t, f"demonstrated '{demo.object_name}' (not trained)",
                            demonstration=demo, demonstrating=None)
        return self._start_training(replace(s, demonstrating=None), demo, t)

    def _start_training(self, s: SupervisorStatus, demo: Demonstration, t: float) -> SupervisorStatus:
        """The start pose: the demonstrated hover orientation and height, the camera over
        start_xy. Training starts in the background; the last object's network leaves the slot."""
        X_WHover = RigidTransform(demo.X_WHover)
        camera_height = float(X_WHover.multiply(self._X_GC).translation()[2])
        look_at = RigidTransform(X_WHover.rotation(), [*self._config.start_xy, 0.0])
        X_WStart = hover_pose_over(look_at, self._X_GC, camera_height)
        asked = s.train_request.sequence + 1 if s.train_request is not None else 0
        return self._go(s, Phase.TRAIN, t, f"training for '{demo.object_name}'", demonstration=demo,
                        X_WStart=X_WStart, training=None, motion=NO_MOTION, model=None,
                        train_request=WorkRequest(asked, t, demo))

    def _train(self, context, s: SupervisorStatus, t: float) -> SupervisorStatus:
        result: WorkResult = self._trained.Eval(context)
        if result.sequence != s.train_request.sequence or result.status is WorkStatus.IDLE:
            return s  # still training
        if result.status is WorkStatus.FAILED:  # the training's error ends the phase, not the simulation
            return self._go(s, Phase.WAIT_DEMO, t, f"training failed: {result.reason}")
        trained: TrainedNet = result.value
        net, info = trained.net, trained.info
        accuracy = info.get("val_accuracy") or 0.0
        if accuracy < self._config.min_accuracy:
            return self._go(s, Phase.WAIT_DEMO, t, (
                f"the network for '{s.demonstration.object_name}' reached only {100 * accuracy:.0f}% validation "
                f"accuracy (needs {100 * self._config.min_accuracy:.0f}%): demonstrate again with the object "
                f"centred in the hover frame, or train longer"), training=info)
        motion = demo_motion(s.demonstration, net, float(self._open[0]))
        return self._go(s, Phase.RETURN, t, f"trained ({info['iterations']} iterations, validation "
                        f"{100 * accuracy:.1f}%)", training=info, motion=motion, reached_at=None, model=trained)

    def _return(self, context, s: SupervisorStatus, t: float) -> SupervisorStatus:
        cfg = self._config
        elapsed = t - s.phase_start
        if elapsed < cfg.open_time:
            return s
        X_WG = self._ee_pose.Eval(context)
        dp = np.linalg.norm(X_WG.translation() - s.X_WStart.translation())
        angle = X_WG.rotation().multiply(s.X_WStart.rotation().inverse()).ToAngleAxis().angle()
        if dp > cfg.reached_tolerance or angle > cfg.reached_angle:
            if elapsed > cfg.open_time + cfg.return_timeout:
                return self._go(s, Phase.READY, t, f"did not reach the start pose in {cfg.return_timeout:.0f} s "
                                f"({100 * dp:.1f} cm, {np.degrees(angle):.1f} deg off): attempting from here")
            return replace(s, reached_at=None)
        if s.reached_at is None:
            return replace(s, reached_at=t)
        if t - s.reached_at >= cfg.dwell:
            return self._go(s, Phase.READY, t)
        return s

    # -- outputs ---------------------------------------------------------------------------
    def _servo_drives(self, context) -> bool:
        """During an attempt, once the servo has taken its number (before that, its outputs
        still belong to the last attempt: a lifted pose and a closed gripper)."""
        s = self.status(context)
        return s.phase == Phase.ATTEMPT and self._servo_status.Eval(context).attempt == s.attempt

    def _scripted(self, context) -> Waypoint:
        s = self.status(context)
        return waypoint_at(list(s.demonstrating.script), context.get_time() - s.phase_start)

    def _calc_pose(self, context, output) -> None:
        s = self.status(context)
        if self._servo_drives(context):
            output.set_value(self._servo_pose.Eval(context))
        elif s.phase == Phase.DEMONSTRATE:
            output.set_value(self._scripted(context).X_WG)
        elif s.phase == Phase.RETURN:
            output.set_value(s.X_WStart)
        else:
            output.set_value(self._ee_pose.Eval(context))

    def _calc_twist(self, context, output) -> None:
        output.SetFromVector(self._servo_twist.Eval(context) if self._servo_drives(context) else np.zeros(6))

    def _calc_mode(self, context, output) -> None:
        s = self.status(context)
        if self._servo_drives(context):
            output.set_value(self._servo_mode.Eval(context))
        elif s.phase == Phase.DEMONSTRATE or (s.phase == Phase.RETURN
                                              and context.get_time() - s.phase_start >= self._config.open_time):
            output.set_value(EeCommandMode.POSE)
        else:
            output.set_value(EeCommandMode.HOLD)

    def _calc_gripper(self, context, output) -> None:
        s = self.status(context)
        if self._servo_drives(context):
            output.SetFromVector(self._servo_gripper.Eval(context))
        elif s.phase == Phase.DEMONSTRATE:
            w = self._scripted(context)
            output.SetFromVector([w.gripper_width, w.gripper_force])
        else:
            output.SetFromVector(self._open)
