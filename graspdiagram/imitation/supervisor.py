"""The task supervisor (seed 000, Fig. 1): a state machine, as a Drake LeafSystem, that turns
interpreted voice commands into registration and picking, one step at a time.

    learn X: observe -> object image -> wait for the person's grasp -> grasp image -> register
             (the Registrar: the store, in one transaction) -> confirm
    pick X:  observe -> segment -> match (the Matcher, targeting X) -> grasp transfer ->
             approach / grasp / lift / hold (the motion system) -> report -> put it back down
             (release: lower, open, rise; requests heard meanwhile wait in the queue);
             not found at a view: scan pose 1..N, then "not found" with where it looked.

Refusals come back as an Outcome on the output port, nothing stored and nothing moved: an
empty or unknown name (with the known names), no hand, a registration the Registrar refuses
(a hand touching nothing, an empty mask), a grasp out of reach or into the table. Requests
heard while busy wait in a bounded queue; one that does not fit is refused with a message. A
request said again while the same one is carried out or waiting (a person repeating
themselves, or answering "did you say X?" with the command) is carried out once: the repeat
gets a REPEATED outcome and never enters the queue.
Nothing is dropped silently; one log line (logger "graspdiagram.supervisor") per step.

Messages are the types of imitation/messages.py; registration goes through a Registrar
(production: imitation/registrar.py, the store in one transaction).

Heavy work never runs in the supervisor's update: it asks for it and acts on the result matched
to its request (graspdiagram/offload.py). At each view it asks the segmenter for a new look
(`look`, a number) and waits for the segmented frame of that look, then for the Matcher's
result on that very frame; it plans the grasp on the frame's depth and camera pose (the
GraspPlanner, asked on `plan_request`) and registers a learned object through the Registrar
(asked on `registration_request`, the store written there in one transaction). Hands count
only when tracked after it started waiting for the grasp.

Inputs (abstract): `command` (language.interpret.Interpretation; a new `sequence` is a new
utterance), `hand_result` (the hand tracker's WorkResult, value list[HandLandmarks]),
`segmented` (SegmentedFrame), `match` (perception.matcher_system.MatchResult),
`motion_status` (MotionStatus), `registration_result`, `plan_result` (WorkResult),
`color_image` (ImageRgba8U), `depth_image` (ImageDepth32F), `camera_pose` (RigidTransform
X_WC): the two registration snapshots.
Outputs: `state` (str), `request` (Request or None), `outcome` (the last Outcome),
`motion_command` (MotionCommand), `target_object` (str or None, for the Matcher), `look` (int:
the segmenter's look number, -1 before the first), `track_hands` (bool: the hand tracker's
enable, true only while waiting for the person's grasp), `registration_request`,
`plan_request` (WorkRequest or None).

The whole machine lives in one abstract state (a SupervisorState, replaced, never mutated) and
advances in a periodic unrestricted update; outputs only read it.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.errors import GraspDiagramError
from graspdiagram.geometry import UP_W
from graspdiagram.imitation.grasp_transfer import GraspPlan, GraspTransferConfig
from graspdiagram.imitation.messages import (
    Motion,
    MotionCommand,
    MotionStatus,
    Outcome,
    PlanRequest,
    RegistrationRequest,
    Request,
    Result,
    Snapshot,
    StepTiming,
)
from graspdiagram.offload import WorkRequest, WorkResult, WorkStatus, frozen
from graspdiagram.language.intent import LEARN, PICK
from graspdiagram.language.interpret import CONFIRM, Interpretation
from graspdiagram.perception.matcher_system import MatchResult, MatchStatus, SupportProvider
from graspdiagram.perception.segmentation.system import NO_LOOK, SegmentedFrame
from graspdiagram.perception.size_cue import SizeCueConfig, measure_segment, size_similarity, stored_size
from graspdiagram.values import CameraIntrinsics, HandLandmarks, LearnedObject

LOG = logging.getLogger("graspdiagram.supervisor")


class Phase(enum.Enum):
    IDLE = "idle"
    OBSERVE = "observe"
    SCAN = "scan"
    OBJECT_IMAGE = "object image"
    WAIT_GRASP = "wait for grasp"
    GRASP_IMAGE = "grasp image"
    REGISTER = "register"
    SEGMENT = "segment"
    MATCH = "match"
    TRANSFER = "grasp transfer"
    GRASP = "approach, grasp, lift, hold"
    RELEASE = "release"


@dataclass(frozen=True)
class SupervisorConfig:
    period_s: float = 0.05  # how often the machine steps
    queue_size: int = 3  # requests waiting while busy; one more is refused
    scan_poses: int = 4  # scan poses visited after the observe pose before "not found"
    grasp_timeout_s: float = 30.0  # waiting for the person's grasp
    motion_timeout_s: float = 30.0  # waiting for the motion system
    work_timeout_s: float = 30.0  # waiting for a segmentation, a match, a plan or a registration
    transfer: GraspTransferConfig = field(default_factory=GraspTransferConfig)
    # The size cue (perception/size_cue.py): a match whose metric size from depth scores below
    # `min_size_similarity` against the stored size counts as not found at that view. Off until
    # the bench on a development set says it wins; records without a stored size skip it.
    size_cue: bool = False
    min_size_similarity: float = 0.3
    size: SizeCueConfig = field(default_factory=SizeCueConfig)


@dataclass(frozen=True)
class SupervisorState:
    phase: Phase = Phase.IDLE
    request: Request | None = None
    queue: tuple[Request, ...] = ()
    last_sequence: int = -1  # the last utterance taken in
    step_start: float = 0.0
    steps: tuple[StepTiming, ...] = ()
    command: MotionCommand = MotionCommand()
    view: int = 0  # 0: the observe pose, i: scan pose i
    looked_at: tuple[str, ...] = ()
    object_view: Snapshot | None = None
    grasp_view: Snapshot | None = None
    hands: tuple[HandLandmarks, ...] = ()
    outcome: Outcome = Outcome()
    look: int = NO_LOOK  # the segmenter's look this request waits for (NO_LOOK: none yet)
    frame: SegmentedFrame | None = None  # the segmented frame being matched
    work: WorkRequest | None = None  # the registration or plan asked for, awaited
    asked: int = -1  # the last work request's sequence

    def __deepcopy__(self, memo):
        return self  # replaced, never mutated: pydrake's state copies share it


def _rgb(image: ImageRgba8U) -> np.ndarray:
    return np.array(image.data[:, :, :3], np.uint8)


def _depth(image: ImageDepth32F) -> np.ndarray:
    return np.array(image.data[:, :, 0], np.float32)


def _view_name(view: int) -> str:
    return "the observe pose" if view == 0 else f"scan pose {view}"


class TaskSupervisor(LeafSystem):
    """See the module docstring."""

    def __init__(self, objects: SupportProvider, intrinsics: CameraIntrinsics, config: SupervisorConfig | None = None):
        super().__init__()
        self.objects = objects
        self.intrinsics = intrinsics
        self.config = cfg = config or SupervisorConfig()
        self._command = self.DeclareAbstractInputPort("command", AbstractValue.Make(Interpretation()))
        self._hands = self.DeclareAbstractInputPort("hand_result", AbstractValue.Make(WorkResult()))
        self._segmented = self.DeclareAbstractInputPort("segmented", AbstractValue.Make(SegmentedFrame()))
        self._match = self.DeclareAbstractInputPort(
            "match", AbstractValue.Make(MatchResult(MatchStatus.NO_TARGET)))
        self._motion = self.DeclareAbstractInputPort("motion_status", AbstractValue.Make(MotionStatus()))
        self._registered = self.DeclareAbstractInputPort("registration_result", AbstractValue.Make(WorkResult()))
        self._planned = self.DeclareAbstractInputPort("plan_result", AbstractValue.Make(WorkResult()))
        self._color = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self._depth_in = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._pose = self.DeclareAbstractInputPort("camera_pose", AbstractValue.Make(RigidTransform()))
        self._state = self.DeclareAbstractState(AbstractValue.Make(SupervisorState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(cfg.period_s, 0.0, self._update)
        held = {self.abstract_state_ticket(self._state)}
        for name, make, get in (
            ("state", lambda: AbstractValue.Make(""), lambda s: s.phase.value),
            ("request", lambda: AbstractValue.Make(None), lambda s: s.request),
            ("outcome", lambda: AbstractValue.Make(Outcome()), lambda s: s.outcome),
            ("motion_command", lambda: AbstractValue.Make(MotionCommand()), lambda s: s.command),
            ("target_object", lambda: AbstractValue.Make(None),
             lambda s: s.request.name if s.request and s.request.intent == PICK else None),
            ("look", lambda: AbstractValue.Make(NO_LOOK), lambda s: s.look),
            ("track_hands", lambda: AbstractValue.Make(False), lambda s: s.phase is Phase.WAIT_GRASP),
            ("registration_request", lambda: AbstractValue.Make(None),
             lambda s: s.work if s.phase is Phase.REGISTER else None),
            ("plan_request", lambda: AbstractValue.Make(None),
             lambda s: s.work if s.phase is Phase.TRANSFER else None),
        ):
            self.DeclareAbstractOutputPort(name, make, self._reader(get), held)

    def _reader(self, get):
        def calc(context, value):
            value.set_value(get(self.state(context)))
        return calc

    def state(self, context) -> SupervisorState:
        return context.get_abstract_state(self._state).get_value()

    # -- the update -------------------------------------------------------------------------

    def _update(self, context, drake_state):
        t = context.get_time()
        s = self._take_in(self.state(context), self._command.Eval(context), t)
        if s.phase is Phase.IDLE and s.queue:
            s = self._start(s, t)
        if s.phase is not Phase.IDLE:
            s = self._advance(s, context, t)
        drake_state.get_mutable_abstract_state(self._state).set_value(s)

    def _take_in(self, s: SupervisorState, cmd: Interpretation, t: float) -> SupervisorState:
        """A new utterance: queued as a request, or refused at once."""
        if cmd.sequence < 0 or cmd.sequence == s.last_sequence:
            return s
        s = replace(s, last_sequence=cmd.sequence)
        if cmd.intent not in (LEARN, PICK):
            if cmd.intent == CONFIRM:  # a question to the person, answered by the next utterance
                LOG.info("t=%.2f heard %r: asking %s", t, cmd.text, cmd.message)
                return s
            return self._refuse_now(s, cmd, t, cmd.message or f"not a command: {cmd.text!r}")
        name = " ".join(((cmd.match if cmd.intent == PICK else cmd.object) or "").split())
        if not cmd.ok:
            return self._refuse_now(s, cmd, t, cmd.message or "the command cannot be carried out")
        if not name:
            return self._refuse_now(s, cmd, t, "which object? the name is empty")
        if cmd.intent == PICK and name not in self._known():
            known = ", ".join(sorted(self._known())) or "none yet"
            return self._refuse_now(s, cmd, t, f"unknown object {name!r}; known objects: {known}")
        request = Request(cmd.intent, name, cmd.text, cmd.sequence, t)
        same = self._same_request(s, request)
        if same is not None:
            return self._finish_outcome(s, Outcome(
                Result.REPEATED, f"'{request.intent} {request.name}' was said again while it {same}: "
                "it is carried out once", request, number=s.outcome.number + 1), t, keep_current=True)
        busy = s.phase is not Phase.IDLE or s.queue
        if len(s.queue) >= self.config.queue_size:
            current = f"'{s.request.intent} {s.request.name}'" if s.request else "other requests"
            return self._finish_outcome(s, Outcome(
                Result.REFUSED, f"busy with {current} and {len(s.queue)} requests waiting; "
                f"'{request.intent} {request.name}' was not taken: say it again later",
                request, number=s.outcome.number + 1), t, keep_current=True)
        if busy:
            LOG.info("t=%.2f queued '%s %s' (%d waiting)", t, request.intent, request.name, len(s.queue) + 1)
        return replace(s, queue=s.queue + (request,))

    @staticmethod
    def _same_request(s: SupervisorState, request: Request) -> str | None:
        """Where the same request (intent and name) already is: "is being carried out", "is
        waiting", or None. A request whose outcome is out (releasing) is over."""
        def same(other: Request | None) -> bool:
            return other is not None and (other.intent, other.name) == (request.intent, request.name)

        if s.phase not in (Phase.IDLE, Phase.RELEASE) and same(s.request):
            return "is being carried out"
        if any(same(queued) for queued in s.queue):
            return "is waiting"
        return None

    def _known(self) -> list[str]:
        return [o.name for o in self.objects.list_objects()]

    def _refuse_now(self, s, cmd: Interpretation, t, message) -> SupervisorState:
        request = Request(cmd.intent, (cmd.match or cmd.object or "").strip(), cmd.text, cmd.sequence, t)
        outcome = Outcome(Result.REFUSED, message, request, number=s.outcome.number + 1)
        return self._finish_outcome(s, outcome, t, keep_current=True)

    def _finish_outcome(self, s, outcome: Outcome, t, keep_current=False, release=False) -> SupervisorState:
        req = outcome.request
        LOG.info("t=%.2f %s '%s %s': %s", t, outcome.result.value, req.intent if req else "",
                 req.name if req else "", outcome.message)
        if keep_current:
            return replace(s, outcome=outcome)
        if release:  # reported; the request ends when the gripper has let go
            return self._go(replace(s, outcome=outcome), Phase.RELEASE, t, self._command_for(s, Motion.RELEASE))
        return replace(SupervisorState(), queue=s.queue, last_sequence=s.last_sequence, outcome=outcome,
                       command=self._command_for(s, Motion.HOLD), look=s.look, asked=s.asked)

    def _start(self, s: SupervisorState, t: float) -> SupervisorState:
        request, queue = s.queue[0], s.queue[1:]
        LOG.info("t=%.2f start '%s %s' (heard %r)", t, request.intent, request.name, request.text)
        s = replace(s, request=request, queue=queue, steps=(), looked_at=(), view=0, object_view=None,
                    grasp_view=None, hands=())
        return self._go(s, Phase.OBSERVE, t, self._command_for(s, Motion.OBSERVE))

    def _command_for(self, s, kind: Motion, scan_index: int = 0, plan=None) -> MotionCommand:
        return MotionCommand(kind, s.command.sequence + 1, scan_index, plan)

    def _go(self, s, phase: Phase, t: float, command: MotionCommand | None = None) -> SupervisorState:
        return replace(s, phase=phase, step_start=t, command=command or s.command)

    def _step_done(self, s, t: float, detail: str = "", compute_s: float = 0.0) -> SupervisorState:
        step = StepTiming(s.phase.value, s.step_start, t, detail, compute_s)
        LOG.info("t=%.2f '%s %s' step %s: %.2f s%s", t, s.request.intent, s.request.name, step.step,
                 step.seconds, f" ({detail})" if detail else "")
        return replace(s, steps=s.steps + (step,))

    def _end(self, s, t: float, result: Result, message: str, step: bool = True, release: bool = False,
             **extra) -> SupervisorState:
        if step:  # the step that ends the request
            s = self._step_done(s, t, message if result is not Result.DONE else "")
        outcome = Outcome(result, message, s.request, s.steps, s.outcome.number + 1,
                          looked_at=s.looked_at, **extra)
        return self._finish_outcome(s, outcome, t, release=release)

    def _snapshot(self, context) -> Snapshot:
        return Snapshot(frozen(_rgb(self._color.Eval(context))), frozen(_depth(self._depth_in.Eval(context))),
                        frozen(self._pose.Eval(context).GetAsMatrix4()))

    def _ask(self, s: SupervisorState, t: float, inputs) -> SupervisorState:
        """Asks for work (a registration, a plan): the port of the phase it is asked in carries it."""
        return replace(s, work=WorkRequest(s.asked + 1, t, inputs), asked=s.asked + 1)

    def _answer(self, s: SupervisorState, port, context) -> WorkResult | None:
        """The result of the work asked for, once it is out (None: not yet; an older request's
        result still on the port is not this one's)."""
        result: WorkResult = port.Eval(context)
        if s.work is None or result.sequence != s.work.sequence or result.status not in (WorkStatus.DONE,
                                                                                        WorkStatus.FAILED):
            return None
        return result

    def _motion_done(self, s, context, t) -> tuple[bool, MotionStatus | None]:
        status: MotionStatus = self._motion.Eval(context)
        if status.sequence == s.command.sequence and status.done:
            return True, status
        if t - s.step_start > self.config.motion_timeout_s:
            return True, MotionStatus(s.command.sequence, True, False, reason=(
                f"the arm did not get there within {self.config.motion_timeout_s:.0f} s"))
        return False, None

    def _advance(self, s: SupervisorState, context, t: float) -> SupervisorState:
        cfg, req = self.config, s.request
        if s.phase in (Phase.OBSERVE, Phase.SCAN):
            done, status = self._motion_done(s, context, t)
            if not done:
                return s
            if not status.ok:
                return self._end(s, t, Result.FAILED,
                                 f"could not reach {_view_name(s.view)}: {status.reason}")
            s = self._step_done(s, t, _view_name(s.view))
            if req.intent == LEARN:
                return self._go(s, Phase.OBJECT_IMAGE, t)
            return self._go(replace(s, look=s.look + 1, frame=None), Phase.SEGMENT, t)  # a new look here
        if s.phase is Phase.OBJECT_IMAGE:
            s = replace(s, object_view=self._snapshot(context))
            s = self._step_done(s, t)
            return self._go(s, Phase.WAIT_GRASP, t)
        if s.phase is Phase.WAIT_GRASP:
            tracked: WorkResult = self._hands.Eval(context)
            seen = tracked.value if tracked.done and tracked.request_time + 1e-9 >= s.step_start else []
            hands = [h for h in seen or [] if h.points_C is not None]
            if hands:
                s = self._step_done(s, t, f"{len(hands)} hand(s)")
                return self._go(replace(s, hands=tuple(hands)), Phase.GRASP_IMAGE, t)
            if t - s.step_start > cfg.grasp_timeout_s:
                return self._end(s, t, Result.REFUSED, f"no hand seen within {cfg.grasp_timeout_s:.0f} s: "
                                 f"show the grasp on {req.name!r} to the camera; nothing stored")
            return s
        if s.phase is Phase.GRASP_IMAGE:
            s = self._step_done(replace(s, grasp_view=self._snapshot(context)), t)
            s = self._ask(s, t, RegistrationRequest(req.name, s.object_view, s.grasp_view, self.intrinsics, s.hands))
            return self._go(s, Phase.REGISTER, t)
        if s.phase is Phase.REGISTER:
            result = self._answer(s, self._registered, context)
            if result is None:
                return self._waited_too_long(s, t, "the Registrar")
            if result.status is WorkStatus.FAILED:
                s = self._step_done(s, t, result.reason, compute_s=result.compute_s)
                return self._end(s, t, Result.REFUSED, f"{req.name!r} not learned: {result.reason}", step=False)
            s = self._step_done(s, t, compute_s=result.compute_s)
            return self._end(s, t, Result.DONE, f"learned {req.name!r}", step=False, learned=result.value)
        if s.phase is Phase.SEGMENT:
            frame: SegmentedFrame = self._segmented.Eval(context)
            if frame.look != s.look:  # not this view's frame yet
                return self._waited_too_long(s, t, "the segmenter")
            s = self._step_done(replace(s, frame=frame), t, f"{len(frame.segments)} segment(s) at {_view_name(s.view)}")
            if not frame.segments:
                return self._next_view(s, t, "no segments")
            return self._go(s, Phase.MATCH, t)
        if s.phase is Phase.MATCH:
            match: MatchResult = self._match.Eval(context)
            if match.look != s.look or match.target_name != req.name:  # not this frame's, for this object, yet
                return self._waited_too_long(s, t, "the Matcher")
            if not match.found:
                s = self._step_done(s, t, f"{match.status.value} (best {match.score:.2f})")
                return self._next_view(s, t, f"best score {match.score:.2f}")
            obj = self.objects.get_object(req.name)
            wrong_size = self._size_mismatch(obj, match, s.frame)
            if wrong_size:
                s = self._step_done(s, t, f"candidate {match.segment_index}: {wrong_size}")
                return self._next_view(s, t, wrong_size)
            s = self._step_done(s, t, f"candidate {match.segment_index}, score {match.score:.2f}")
            s = replace(s, looked_at=s.looked_at + (self._where(s),))
            plan = PlanRequest(obj, match.segment, s.frame.depth, self.intrinsics, s.frame.X_WC, match.rotation,
                               cfg.transfer, s.frame.exclude)
            return self._go(self._ask(s, t, plan), Phase.TRANSFER, t)
        if s.phase is Phase.TRANSFER:
            result = self._answer(s, self._planned, context)
            if result is None:
                return self._waited_too_long(s, t, "the grasp planner")
            if result.status is WorkStatus.FAILED:
                s = self._step_done(s, t, result.reason, compute_s=result.compute_s)
                return self._end(s, t, Result.FAILED, f"planning the grasp of {req.name!r} failed: {result.reason}",
                                 step=False)
            plan: GraspPlan = result.value
            if not plan.ok:
                s = self._step_done(s, t, plan.reason, compute_s=result.compute_s)
                return self._end(s, t, Result.REFUSED,
                                 f"found {req.name!r} but will not grasp it: {plan.reason}", plan=plan, step=False)
            s = self._step_done(s, t, plan.adjustments(), compute_s=result.compute_s)
            return self._go(s, Phase.GRASP, t, self._command_for(s, Motion.GRASP, plan=plan))
        if s.phase is Phase.GRASP:
            done, status = self._motion_done(s, context, t)
            if not done:
                return s
            if not status.ok:
                return self._end(s, t, Result.FAILED, f"the grasp of {req.name!r} failed: {status.reason}",
                                 release=True, plan=s.command.plan)
            return self._end(s, t, Result.DONE, f"holding {req.name!r}", release=True, plan=s.command.plan)
        if s.phase is Phase.RELEASE:
            done, status = self._motion_done(s, context, t)
            if not done:
                return s
            if not status.ok:
                LOG.warning("t=%.2f release after '%s %s': %s", t, req.intent, req.name, status.reason)
            return self._finish_release(s, t)
        return s

    def _waited_too_long(self, s: SupervisorState, t: float, who: str) -> SupervisorState:
        """Still waiting for `who`'s result; past work_timeout_s the request fails, saying so."""
        if t - s.step_start > self.config.work_timeout_s:
            return self._end(s, t, Result.FAILED, f"{who} gave no result within {self.config.work_timeout_s:.0f} s")
        return s

    def _finish_release(self, s, t: float) -> SupervisorState:
        LOG.info("t=%.2f '%s %s': released, idle", t, s.request.intent, s.request.name)
        return replace(SupervisorState(), queue=s.queue, last_sequence=s.last_sequence, outcome=s.outcome,
                       command=self._command_for(s, Motion.HOLD), look=s.look, asked=s.asked)

    def _size_mismatch(self, obj: LearnedObject, match: MatchResult, frame: SegmentedFrame) -> str:
        """Why the match's size rules it out ("" when it does not, or the cue is off)."""
        stored = stored_size(obj)
        if not self.config.size_cue or stored is None:
            return ""
        up_C = frame.X_WC[:3, :3].T @ UP_W
        try:
            size = measure_segment(match.segment, frame.depth, self.intrinsics, up_C, self.config.size)
        except GraspDiagramError as err:
            return f"no size: {err.problem}"
        score = size_similarity(size, stored, self.config.size)
        if score >= self.config.min_size_similarity:
            return ""
        return (f"size {100 * size.length:.1f} x {100 * size.width:.1f} cm, stored "
                f"{100 * stored.length:.1f} x {100 * stored.width:.1f} cm (similarity {score:.2f})")

    @staticmethod
    def _where(s) -> str:
        """The view, and where the camera was when its frame was taken."""
        p = s.frame.X_WC[:3, 3] if s.frame is not None and s.frame.X_WC is not None else np.full(3, np.nan)
        return f"{_view_name(s.view)} (camera at {np.round(p, 2).tolist()})"

    def _next_view(self, s, t, why: str) -> SupervisorState:
        s = replace(s, looked_at=s.looked_at + (self._where(s),))
        if s.view >= self.config.scan_poses:
            where = "; ".join(s.looked_at)
            return self._end(s, t, Result.NOT_FOUND, f"{s.request.name!r} not found; looked at {where}",
                             step=False)
        view = s.view + 1
        LOG.info("t=%.2f '%s %s': not at %s (%s), scanning %s", t, s.request.intent, s.request.name,
                 _view_name(s.view), why, _view_name(view))
        s = replace(s, view=view)
        return self._go(s, Phase.SCAN, t, self._command_for(s, Motion.SCAN, scan_index=view))
