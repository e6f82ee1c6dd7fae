"""An imitation session: the one imitation diagram simulated for the whole run while a person
(simulated, or real at a console) teaches objects, tidies the table and asks for objects.

The robot's side is the diagram (built once, never rebuilt); the person acts on the world
between simulation steps (simulated/person.py) and speaks into the diagram's Inbox. Where the
objects lie is the session's world (harness/world.py): the diagram's own simulated station,
hwsim in another process beside the diagram on the hardware station (picks only, in real time),
or a real lab (no truth read: the console's, harness/console.py).

Each request ends in a RequestRow: what was asked, what the robot heard and acted on, its
outcome and steps, what really happened in the world (station/grasp_check.py's judge, sampled
through the whole request: the object lifted and held, no other lifted or knocked off; the grip
error against the person's pinch), the simulated time from the end of the utterance to each
phase, and the compute time of each model's calls. A request is one request: the session acts
only on the robot's answers to its own utterances, and an outcome for any other (a stale
repeat) is a harness error of the row, never the robot's result.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from graspdiagram.errors import GraspDiagramError, PerceptionError
from graspdiagram.geometry import inverse
from graspdiagram.harness.timing import ModelTimers
from graspdiagram.harness.world import SimulatedWorld, World
from graspdiagram.imitation.diagram import ImitationDiagram, Voice
from graspdiagram.imitation.messages import Outcome, Result
from graspdiagram.language.interpret import CONFIRM
from graspdiagram.offload import Timing
from graspdiagram.language.names import same_name
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.person import Layout, SimulatedPerson
from graspdiagram.station import ports
from graspdiagram.station.fault_reset import FaultReset
from graspdiagram.station.grasp_check import LIFTED_AND_HELD, PickSamples, judge_pick, object_heights, pinch_error
from graspdiagram.station.simulator import make_simulator

LOG = logging.getLogger("graspdiagram.session")


@dataclass(frozen=True)
class SessionConfig:
    step_s: float = 0.05  # the person looks and acts this often (simulated seconds)
    request_timeout_s: float = 90.0  # simulated seconds a request may take before giving up
    attempts: int = 2  # the person says a request again (another way) when it is refused
    # the robot's questions ("did you say X?", "which one?") the person answers per request, at
    # most: "yes", or the name again, alone and slowly (simulated.voice.answer_words)
    turns: int = 4
    settle_s: float = 0.8  # after the person moves objects


@dataclass(frozen=True)
class Pinch:
    """The person's demonstrated pinch in the object's true frame O."""

    centre_O: np.ndarray  # between the thumb and index targets
    axis_O: np.ndarray  # thumb to index (the closing axis a gripper should take)


@dataclass
class RequestRow:
    intent: str  # "learn" | "pick" | "said" (an utterance of the user's own)
    name: str  # what was asked for, as the person says it
    instance: str  # the object instance meant
    result: str = ""
    message: str = ""
    heard: str = ""  # the text the robot acted on
    acted_on: str = ""  # the robot's request: "learn NAME" / "pick NAME" (NAME as stored)
    stored_name: str = ""  # the object's name in the store (a learn: the name it was stored under)
    attempts: int = 0  # times the person said the request (another way after a refusal)
    turns: int = 0  # "did you say X?" questions the robot asked
    picked: str | None = None  # the instance lifted and held (None: nothing, or no truth read)
    judge: str = ""  # the judge's verdict on the world (pick rows)
    grip_error_cm: float | None = None
    grip_angle_deg: float | None = None
    scans: int = 0
    # simulated seconds from the end of the utterance the robot acted on to each phase's end:
    # heard (the request taken), located (the match), grasped (fingers closed, lift begun),
    # lifted_and_held (the outcome)
    phases: dict = field(default_factory=dict)
    compute_s: dict = field(default_factory=dict)  # wall seconds of each step's computation
    request_to_lift_robot_seconds: float | None = None  # a pick: simulated time + compute
    sim_seconds: float = 0.0  # end of the first utterance to the outcome, simulated time
    wall_seconds_simulation: float = 0.0  # the same on the wall clock of a simulation run as fast as it goes
    harness_error: str = ""  # the harness, not the robot, failed this row (counted apart)
    notes: list[str] = field(default_factory=list)  # e.g. repeats the robot dropped
    steps: list[dict] = field(default_factory=list)
    layout: dict = field(default_factory=dict)  # instance -> [x, y, z, roll, pitch, yaw] (deg) on the table

    @property
    def learned_wrong_name(self) -> bool:
        return self.intent == "learn" and self.result == Result.DONE.value and not same_name(self.stored_name,
                                                                                               self.name)

    @property
    def acted_on_another(self) -> bool:
        """A pick the robot carried out for another stored name than the target's (it misheard)."""
        return self.intent == "pick" and bool(self.acted_on) and bool(self.stored_name) and \
            self.acted_on != f"pick {self.stored_name}"

    @property
    def success(self) -> bool:
        """Done, and: a learn stored under the spoken name; a pick of a known instance judged
        lifted and held with nothing else (where the world has no truth, done is all we know)."""
        if self.harness_error or self.result != Result.DONE.value:
            return False
        if self.intent == "learn":
            return not self.learned_wrong_name
        if self.intent == "pick" and self.instance and self.judge:
            return self.judge == LIFTED_AND_HELD and self.picked == self.instance
        return True

    def as_dict(self) -> dict:
        return {**asdict(self), "success": self.success, "learned_wrong_name": self.learned_wrong_name,
                "acted_on_another": self.acted_on_another}


def layout_record(layout: Layout) -> dict:
    """Each instance's pose on the table as numbers a user can put back: [x, y, z, r, p, y(deg)]."""
    return {name: [*np.round(X.translation(), 4).tolist(),
                   *np.round(np.degrees(X.rotation().ToRollPitchYaw().vector()), 2).tolist()]
            for name, X in layout.poses.items()}


class ImitationSession:
    """Runs requests on one built imitation diagram in its world (default: the diagram's own
    simulated station, with the person's hand)."""

    def __init__(self, built: ImitationDiagram, scenario: Scenario, person: SimulatedPerson | None,
                 config: SessionConfig | None = None, watched: bool = False, on_step=None,
                 world: World | None = None, timers: ModelTimers | None = None):
        self.built, self.person = built, person
        self.config = config or SessionConfig()
        self.world = world or SimulatedWorld(built.station, person)
        self.timers = timers
        self.simulator = make_simulator(built.diagram, scenario, watched=watched)
        if self.world.paced:  # at the scenario's rate: hwsim's, and 1.0 with a real arm
            self.simulator.set_target_realtime_rate(scenario.hardware.time_scale)
        self.root = self.simulator.get_mutable_context()
        self.station = built.station
        self.on_step = on_step  # called with the session after every step (e.g. meshcat text)
        self.demonstrated: dict[str, Pinch] = {}  # instance -> the person's pinch
        self.stored: dict[str, str] = {}  # instance -> the name the robot stored it under
        self.layout = Layout({})  # where the person last put the objects
        self._resets = FaultReset(built.diagram, self.root)
        self.simulator.Initialize()
        self.world.withdraw_hand(self.root)

    # -- reading the diagram ----------------------------------------------------------------
    def _station_context(self):
        return self.station.GetMyMutableContextFromRoot(self.root)

    def _fault_note(self) -> str:
        """What the station reports as a fault (a hardware station holds until reset)."""
        fault = self._resets.fault
        return f" (station fault: {fault})" if fault else ""

    def start(self) -> None:
        """Until the robot's streams flow with no fault and the world reports its objects
        (FaultReset), or gives up after the world's startup_s."""
        self._resets.until_clear(lambda: self._advance(self.config.step_s), lambda: self.time, self.world.startup_s,
                                 not_before=self.config.step_s,
                                 ready=self.world.ready, not_ready=GraspDiagramError(
                                     "the world reports no object poses",
                                     "start graspdiagram hwsim with the session's objects, on the same LCM bus"))

    def output(self, name: str):
        return self.built.diagram.GetOutputPort(name).Eval(self.root)

    @property
    def time(self) -> float:
        return self.root.get_time()

    def _advance(self, seconds: float) -> None:
        self.simulator.AdvanceTo(self.time + seconds)
        if self.on_step is not None:
            self.on_step(self)

    def settle(self, seconds: float | None = None) -> None:
        end = self.time + (self.config.settle_s if seconds is None else seconds)
        while self.time < end - 1e-9:
            self._advance(min(self.config.step_s, end - self.time))

    def arrange(self, layout: Layout) -> str:
        """The person moves the objects (the robot idle), then they settle. Returns "" or, where
        the simulation diverged while they settled, why (the world is then as it was before)."""
        saved = self.root.Clone()
        try:
            self.world.put(self.root, layout.poses)
            end = self.time + self.config.request_timeout_s
            while not self.world.arrived(layout.poses, layout.stacked):
                if self.time >= end:
                    raise GraspDiagramError("the world did not put the objects where the person asked",
                                            "check that graspdiagram hwsim runs on the same LCM bus")
                self._advance(self.config.step_s)
            self.settle(self.config.settle_s + self.world.frames_s)
        except RuntimeError as err:
            return self._restore(saved, err)
        self.layout = layout
        return ""

    def _restore(self, saved, err: RuntimeError) -> str:
        """Puts the world back as it was (a diverged contact simulation cannot go on). The
        diagram's state comes back with the context (the workers' requests and results with it:
        offload.py resubmits a request whose result it lacks); what lives outside it, the object
        store, is unchanged, and the Inbox is emptied."""
        why = str(err).strip().splitlines()[-1][-160:]
        LOG.warning("the simulation diverged (%s): back to t=%.2f", why, saved.get_time())
        self.root.SetTimeStateAndParametersFrom(saved)
        while self.built.inbox.take() is not None:
            pass
        self.simulator.Initialize()
        return f"the simulation diverged ({why})"

    # -- requests ---------------------------------------------------------------------------
    def learn(self, instance: str) -> RequestRow:
        """Teaches `instance` by its spoken name (it should lie alone in view: see
        SimulatedPerson.teach_layout)."""
        self.world.check_teaching(instance)
        return self._request("learn", instance)

    def pick(self, instance: str) -> RequestRow:
        return self._request("pick", instance)

    def _request(self, intent: str, instance: str) -> RequestRow:
        """Says the request (again, another way, while it is refused), acting as the person
        does until the robot is idle again."""
        row = RequestRow(intent, self.person.spoken_name(instance), instance, layout=layout_record(self.layout),
                         stored_name=self.stored.get(instance, "") if intent == "pick" else "")
        saved = self.root.Clone()
        try:
            run = _Run(self, row, instance)
            for attempt in range(self.config.attempts):
                row.attempts = attempt + 1
                outcome = run.attempt(lambda k: self.person.request(intent, instance, attempt + k))
                if outcome is None or outcome.result is not Result.REFUSED:
                    break
        except RuntimeError as err:
            row.result, row.message = Result.FAILED.value, self._restore(saved, err)
            row.picked = None
            return row
        self.world.withdraw_hand(self.root)
        run.finish(outcome)
        LOG.info("%s %r (%s): %s: %s", intent, row.name, instance, row.result, row.message)
        return row

    def say(self, utterance, source: str = "") -> RequestRow:
        """Plays an utterance of the user's own (e.g. `demo --say FILE`, the console): whatever
        it asks is carried out; the row says what was heard, done and, where the world has the
        truth, lifted."""
        row = RequestRow("said", source, "", layout=layout_record(self.layout))
        run = _Run(self, row, None)
        outcome = run.attempt(lambda k: utterance)
        if outcome is not None and outcome.request is not None:
            row.intent, row.name = outcome.request.intent, outcome.request.name
        run.finish(outcome)
        return row


class _Run:
    """One row's request being carried out: the utterances said for it (by their sequence
    numbers, as the diagram's UtteranceSource numbers them), the judge's samples, the timings."""

    def __init__(self, session: ImitationSession, row: RequestRow, instance: str | None):
        self.session, self.row, self.instance = session, row, instance
        self.mine: dict[int, float] = {}  # sequence of this row's utterances -> when taken (end of utterance)
        self.seen = session.output("heard").sequence
        self.answered: set[int] = set()  # questions already answered
        self.last = session.output("outcome").number
        self.wall0, self.sim0 = time.perf_counter(), session.time
        self.compute0 = session.timers.totals() if session.timers is not None else None
        world = session.world
        self.truth = world.has_truth and bool(world.objects)
        self.samples = PickSamples(instance or "", self._heights()) if self.truth else None
        self.X_WO_before = world.object_pose(session.root, instance) if self.truth and instance else None
        self.grasped_at: float | None = None
        self.outcome_at: float | None = None
        self.X_OG_held: np.ndarray | None = None  # the robot's hand in the object's true frame, when it holds

    def _heights(self) -> dict[str, float]:
        world, root = self.session.world, self.session.root
        return object_heights({name: world.object_pose(root, name) for name in world.objects})

    def _take_heard(self) -> None:
        heard = self.session.output("heard")
        if heard.sequence != self.seen:  # the source took our next utterance (only we speak)
            self.seen = heard.sequence
            self.mine[heard.sequence] = heard.at

    def attempt(self, say_next) -> Outcome | None:
        """Says say_next(0), then acts as the person until the robot is idle with an outcome
        for one of this row's utterances (or the request times out: None)."""
        s, cfg, row = self.session, self.session.config, self.row
        s.built.inbox.say(say_next(0))
        pinched = False
        outcome = None
        start = s.time
        while s.time - start < cfg.request_timeout_s:
            s._advance(cfg.step_s)
            self._take_heard()
            state = s.output("state")
            heard = s.output("interpretation")
            if heard.intent == CONFIRM and heard.sequence in self.mine and heard.sequence not in self.answered:
                # "did you say X?" / "which one?": the person answers as a person would, "yes"
                # when it is what they said or meant, else the name again, alone and slowly
                self.answered.add(heard.sequence)
                row.turns += 1
                if row.turns > cfg.turns or self.instance is None or s.person is None:
                    row.message = f"the robot asked {heard.message!r}; the person did not answer again"
                    return None
                meant = s.stored.get(self.instance) if row.intent == "pick" else None
                answer = s.person.answer(heard, self.instance, row.turns, meant)
                if isinstance(answer, str) and s.built.voice.value != "text":  # words a listening robot cannot hear
                    row.message = f"the robot asked {heard.message!r}; the person's answer has no audio"
                    return None
                LOG.info("asked %r: the person answers %r", heard.message,
                         answer if isinstance(answer, str) else answer.source or "a clip")
                s.built.inbox.say(answer)
            if row.intent == "learn" and state == "wait for grasp" and not pinched:
                self._pinch()
                pinched = True
            if pinched and state in ("register", "idle"):
                s.world.withdraw_hand(s.root)
            if self.samples is not None and row.intent != "learn":
                self._sample()
            current = s.output("outcome")
            if current.number > self.last:
                self.last = current.number
                outcome = self._take_outcome(current) or outcome
            if outcome is not None and state == "idle":
                return outcome
        return outcome

    def _pinch(self) -> None:
        s, row = self.session, self.row
        try:
            pose_target = s.world.pinch(s.root, self.instance, s.station.camera_intrinsics)
        except PerceptionError as err:  # the simulated person could not plan a pinch
            row.harness_error = f"the simulated person could not pinch {self.instance!r}: {err.problem}"
            return
        if pose_target is None or self.X_WO_before is None:
            return
        _, target = pose_target
        X_OW = inverse(self.X_WO_before.GetAsMatrix4())
        centre = (X_OW @ np.append(0.5 * (target.thumb_W + target.index_W), 1.0))[:3]
        axis = X_OW[:3, :3] @ (np.asarray(target.index_W) - np.asarray(target.thumb_W))
        s.demonstrated[self.instance] = Pinch(centre, axis)
        if s.person is not None and not s.person.hand_in_view(s._station_context(), s.station.camera_intrinsics):
            row.harness_error = (f"the simulated person's hand is not in the wrist camera's view when pinching "
                                 f"{self.instance!r} (from every side it tried)")

    def _sample(self) -> None:
        s = self.session
        width = float(s.station.GetOutputPort(ports.GRIPPER_STATE).Eval(s._station_context())[0])
        self.samples.sample(s.time, self._heights(), width)
        if self.grasped_at is None and s.built.motion.state(s.built.motion.GetMyContextFromRoot(s.root)).phase == "lift":
            self.grasped_at = s.time

    def _take_outcome(self, current: Outcome) -> Outcome | None:
        """The row's outcome, or None: a repeat the robot dropped (noted), or an outcome for an
        utterance this row never said (a harness error: the rows are out of step)."""
        row, s = self.row, self.session
        request = current.request
        if request is None or request.sequence not in self.mine:
            what = f"'{request.intent} {request.name}' (heard {request.text!r})" if request else "no request"
            row.harness_error = f"out of step: the robot answered {what}, not this row's request"
            LOG.warning("%s", row.harness_error)
            return None
        if current.result is Result.REPEATED:
            row.notes.append(current.message)
            return None
        self.outcome_at = s.time
        if current.result is Result.DONE and request.intent == "pick" and self.truth and self.instance:
            # where the robot reports its hand (on hardware: from the measured joints), in the
            # held object's true frame at this moment
            X_WG = s.station.GetOutputPort(ports.EE_POSE).Eval(s._station_context())
            X_WO = s.world.object_pose(s.root, self.instance)
            self.X_OG_held = X_WO.inverse().multiply(X_WG).GetAsMatrix4()
        return current

    def finish(self, outcome: Outcome | None) -> None:
        """Fills the row from the outcome, the judge's samples and the timers."""
        s, row = self.session, self.row
        row.sim_seconds = (self.outcome_at or s.time) - self.sim0
        row.wall_seconds_simulation = time.perf_counter() - self.wall0
        if outcome is None:
            row.result = Result.FAILED.value
            row.message = row.message or f"no outcome within {s.config.request_timeout_s:.0f} s"
            return
        request = outcome.request
        row.result, row.message = outcome.result.value, outcome.message + s._fault_note()
        row.heard = request.text
        row.acted_on = f"{request.intent} {request.name}"
        if outcome.learned is not None:
            row.stored_name = outcome.learned.name
            if self.instance:
                s.stored[self.instance] = outcome.learned.name
        row.steps = [{"step": st.step, "seconds": round(st.seconds, 3), "detail": st.detail,
                      "compute_s": round(st.compute_s, 4)} for st in outcome.steps]
        row.scans = sum(1 for st in outcome.steps if st.step == "scan")
        self._timings(outcome)
        if request.intent == "pick" and self.samples is not None:
            self._judge(outcome)

    def _timings(self, outcome: Outcome) -> None:
        s, row = self.session, self.row
        request = outcome.request
        spoken_end = self.mine.get(request.sequence, self.sim0)
        phases = {"heard": request.heard_at - spoken_end}
        located = [st for st in outcome.steps if st.step == "match" and st.detail.startswith("candidate")]
        if located:
            phases["located"] = located[-1].end - spoken_end
        if self.grasped_at is not None:
            phases["grasped"] = self.grasped_at - spoken_end
        if outcome.result is Result.DONE and self.outcome_at is not None:
            phases["lifted_and_held" if request.intent == "pick" else "learned"] = self.outcome_at - spoken_end
        row.phases = {k: round(v, 3) for k, v in phases.items()}
        compute = {}
        if s.timers is not None:
            now = s.timers.totals()
            compute = {k: now[k] - self.compute0[k] for k in now}
        steps = {st.step: st.compute_s for st in outcome.steps}
        if request.intent == "learn":
            compute = {"speech": compute.get("speech", 0.0), "registration": steps.get("register", 0.0)}
        else:
            compute["planning"] = steps.get("grasp transfer", 0.0)
        row.compute_s = {k: round(v, 4) for k, v in compute.items()}
        if request.intent == "pick" and "lifted_and_held" in phases:
            row.request_to_lift_robot_seconds = round(phases["lifted_and_held"] - self._modelled(outcome)
                                                      + sum(compute.values()), 3)

    def _modelled(self, outcome: Outcome) -> float:
        """The simulated seconds a pick spent waiting on its heavy steps' modelled latencies
        (MODELLED timing; 0 where results come when ready): what the measured compute replaces
        in a robot's latency."""
        built = self.session.built
        if built.timing is not Timing.MODELLED:
            return 0.0
        lat = built.latencies
        looks = sum(1 for st in outcome.steps if st.step == "segment")
        matched = sum(1 for st in outcome.steps if st.step == "match")
        speech = lat.speech if built.voice is Voice.AUDIO else 0.0
        return speech + looks * lat.segmentation + matched * lat.matching + lat.planning

    def _judge(self, outcome: Outcome) -> None:
        """What really happened in the world, by station/grasp_check.py's judge."""
        s, row = self.session, self.row
        errors = (None, None)
        pinch = s.demonstrated.get(self.instance) if self.instance else None
        if self.X_OG_held is not None and pinch is not None:
            errors = pinch_error(self.X_OG_held, pinch.centre_O, pinch.axis_O)
        verdict = judge_pick(self.samples, errors=errors)
        row.picked, row.judge = verdict.picked, verdict.reason
        if verdict.picked == self.instance and verdict.success:
            row.grip_error_cm = None if errors[0] is None else round(100 * errors[0], 3)
            row.grip_angle_deg = None if errors[1] is None else round(float(np.degrees(errors[1])), 2)
        elif outcome.result is Result.DONE and self.instance is not None:
            # the robot believed it held the object; the world says otherwise
            row.message += f" (judge: {verdict.reason})"
