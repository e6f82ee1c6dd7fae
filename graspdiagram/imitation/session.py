"""A simulated imitation session: the one imitation diagram simulated for the whole run while the
simulated person teaches objects, tidies the table and asks for objects by voice.

The robot's side is the diagram (built once, never rebuilt); the person acts on the world between
simulation steps (simulated/person.py) and speaks into the diagram's Inbox. The world is the
session's table (imitation/tables.py): the diagram's own simulated station, hwsim in another
process beside the diagram on the hardware station (picks only, in real time), or a real lab
(no person simulated, no truth read: the console's, imitation/console.py). Each request ends in
a RequestRow: what was asked and heard, the supervisor's outcome and steps, and what really
happened in the simulated world (which object was lifted; the grip error against the
demonstrated grasp moved by the object's true pose; the wall-clock times).
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from graspdiagram.errors import GraspDiagramError
from graspdiagram.geometry import inverse
from graspdiagram.imitation.diagram import ImitationDiagram
from graspdiagram.imitation.messages import Outcome, Result
from graspdiagram.imitation.tables import SimulatedTable
from graspdiagram.language.interpret import CONFIRM
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.person import Layout, SimulatedPerson
from graspdiagram.station import ports
from graspdiagram.station.fault_reset import FaultReset
from graspdiagram.station.simulator import make_simulator

LOG = logging.getLogger("graspdiagram.session")

@dataclass(frozen=True)
class SessionConfig:
    step_s: float = 0.05  # the person looks and acts this often (simulated seconds)
    request_timeout_s: float = 90.0  # simulated seconds a request may take before giving up
    attempts: int = 2  # the person says a request again (another way) when it is refused
    settle_s: float = 0.8  # after the person moves objects
    lifted_m: float = 0.04  # an object this much higher than before the request was picked


@dataclass
class RequestRow:
    intent: str
    name: str  # what was asked for (the stored name for a pick)
    instance: str  # the object instance meant
    result: str = ""
    message: str = ""
    heard: str = ""
    attempts: int = 0
    picked: str | None = None  # the instance lifted (None: nothing)
    grip_error_cm: float | None = None
    scans: int = 0
    sim_seconds: float = 0.0  # end of the utterance to the outcome, simulated time
    wall_seconds: float = 0.0  # the same, wall clock (a pick: the object lifted and held)
    steps: list[dict] = field(default_factory=list)
    layout: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        if self.intent == "learn":
            return self.result == Result.DONE.value
        return self.result == Result.DONE.value and self.picked == self.instance

    def as_dict(self) -> dict:
        return {**asdict(self), "success": self.success}


class ImitationSession:
    """Runs requests on one built imitation diagram at its table (default: the diagram's own
    simulated station, with the person's hand; imitation/tables.py)."""

    def __init__(self, built: ImitationDiagram, scenario: Scenario, person: SimulatedPerson | None,
                 config: SessionConfig | None = None, watched: bool = False, on_step=None, table=None):
        self.built, self.person = built, person
        self.config = config or SessionConfig()
        self.table = table or SimulatedTable(built.station, person)
        self.simulator = make_simulator(built.diagram, scenario, watched=watched)
        if self.table.paced:
            self.simulator.set_target_realtime_rate(1.0)
        self.root = self.simulator.get_mutable_context()
        self.station = built.station
        self.on_step = on_step  # called with the session after every step (e.g. meshcat text)
        self.demonstrated: dict[str, np.ndarray] = {}  # instance -> pinch centre in its true frame O
        self._resets = FaultReset(built.diagram, self.root)
        self.simulator.Initialize()
        self.table.withdraw_hand(self.root)

    # -- reading the diagram ----------------------------------------------------------------
    def _station_context(self):
        return self.station.GetMyMutableContextFromRoot(self.root)

    def _fault_note(self) -> str:
        """What the station reports as a fault (a hardware station holds until reset)."""
        fault = self._resets.fault
        return f" (station fault: {fault})" if fault else ""

    def start(self) -> None:
        """Until the robot's streams flow with no fault and the table reports its objects
        (FaultReset), or gives up after the table's startup_s."""
        self._resets.until_clear(lambda: self._advance(self.config.step_s), lambda: self.time, self.table.startup_s,
                                 not_before=self.config.step_s,
                                 ready=self.table.ready, not_ready=GraspDiagramError(
                                     "the table reports no object poses",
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
            self.table.put(self.root, layout)
            end = self.time + self.config.request_timeout_s
            while not self.table.arrived(layout):
                if self.time >= end:
                    raise GraspDiagramError("the table did not put the objects where the person asked",
                                            "check that graspdiagram hwsim runs on the same LCM bus")
                self._advance(self.config.step_s)
            self.settle(self.config.settle_s + self.table.frames_s)
        except RuntimeError as err:
            return self._restore(saved, err)
        return ""

    def _restore(self, saved, err: RuntimeError) -> str:
        """Puts the world back as it was (a diverged contact simulation cannot go on)."""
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
        self.table.check_teaching(instance)
        return self._request("learn", instance)

    def pick(self, instance: str) -> RequestRow:
        return self._request("pick", instance)

    def _request(self, intent: str, instance: str) -> RequestRow:
        """Says the request (again, another way, while it is refused), acting as the person
        does until the robot is idle again."""
        row = RequestRow(intent, self.person.spoken_name(instance), instance)
        heights = self._heights()
        X_WO_taught = self.table.object_pose(self.root, instance)
        wall0, sim0 = time.perf_counter(), self.time
        outcome = None
        saved = self.root.Clone()
        try:
            for attempt in range(self.config.attempts):
                row.attempts = attempt + 1
                outcome = self._one_attempt(row, intent, instance, attempt, heights, X_WO_taught, wall0, sim0)
                if outcome is None or outcome.result is not Result.REFUSED:
                    break
        except RuntimeError as err:
            row.result, row.message = Result.FAILED.value, self._restore(saved, err)
            row.picked = None
            return row
        self.table.withdraw_hand(self.root)
        if outcome is None:
            row.result = Result.FAILED.value
            row.message = row.message or f"no outcome within {self.config.request_timeout_s:.0f} s"
            return row
        row.result, row.message = outcome.result.value, outcome.message + self._fault_note()
        row.heard = outcome.request.text if outcome.request else ""
        row.steps = [{"step": s.step, "seconds": round(s.seconds, 3), "detail": s.detail,
                      "compute_s": round(s.compute_s, 4)} for s in outcome.steps]
        row.scans = sum(1 for s in outcome.steps if s.step == "scan")
        LOG.info("%s %r (%s): %s: %s", intent, row.name, instance, row.result, row.message)
        return row

    def say(self, utterance, source: str = "") -> RequestRow:
        """Plays an utterance of the user's own (e.g. `demo --say FILE`): whatever it asks is
        carried out; the row says what was heard, done and lifted."""
        row = RequestRow("said", source, "")
        heights = self._heights()
        wall0, sim0 = time.perf_counter(), self.time
        outcome = self._one_attempt(row, "said", None, 0, heights, None, wall0, sim0, utterance=utterance)
        if outcome is None:
            row.result, row.message = Result.FAILED.value, f"no outcome within {self.config.request_timeout_s:.0f} s"
            return row
        row.result, row.message = outcome.result.value, outcome.message + self._fault_note()
        if outcome.request is not None:
            row.intent, row.heard = outcome.request.intent, outcome.request.text
            row.name = row.instance = outcome.request.name
        return row

    def _one_attempt(self, row, intent, instance, attempt, heights, X_WO_taught, wall0, sim0,
                     utterance=None) -> Outcome | None:
        cfg = self.config
        last = self.output("outcome").number
        self.built.inbox.say(utterance if utterance is not None else self.person.request(intent, instance, attempt))
        asked = -1
        pinched = False
        outcome = None
        start = self.time
        while self.time - start < cfg.request_timeout_s:
            self._advance(cfg.step_s)
            state = self.output("state")
            heard = self.output("interpretation")
            if heard.intent == CONFIRM and heard.sequence != asked and instance is not None:
                # "did you say X?": the person answers by saying the request again, another
                # way, which the interpreter takes as a new command; asked again, it gives up
                if asked >= 0:
                    row.message = f"the robot asked twice ({heard.message}); the person gave up"
                    return None
                asked = heard.sequence
                LOG.info("asked %r: saying the request again", heard.message)
                self.built.inbox.say(self.person.request(intent, instance, attempt + 1))
            if intent == "learn" and state == "wait for grasp" and not pinched:
                pose_target = self.table.pinch(self.root, instance, self.station.camera_intrinsics)
                self.demonstrated[instance] = _in_frame(X_WO_taught, pose_target)
                pinched = True
            if pinched and state in ("register", "idle"):
                self.table.withdraw_hand(self.root)
            current = self.output("outcome")
            if outcome is None and current.number > last:
                outcome = current
                row.wall_seconds = time.perf_counter() - wall0
                row.sim_seconds = self.time - sim0
                if outcome.result is Result.DONE and outcome.request is not None and outcome.request.intent == "pick":
                    self._judge(row, heights)
            if outcome is not None and state == "idle":
                return outcome
        return outcome

    def _heights(self) -> dict[str, float]:
        return {name: float(self.table.object_pose(self.root, name).translation()[2]) for name in self.table.objects}

    def _judge(self, row: RequestRow, before: dict[str, float]) -> None:
        """Which object is up in the gripper now, and how far the grasp is from the demonstrated one
        (nothing where the table reads no truth: a real lab)."""
        if not before:
            return
        rise = {n: self.table.object_pose(self.root, n).translation()[2] - z for n, z in before.items()}
        name, up = max(rise.items(), key=lambda kv: kv[1])
        row.picked = name if up > self.config.lifted_m else None
        demo = self.demonstrated.get(row.instance)
        if row.picked == row.instance and demo is not None:
            # where the robot reports its hand (on hardware: from the measured joints)
            X_WG = self.station.GetOutputPort(ports.EE_POSE).Eval(self._station_context()).GetAsMatrix4()
            X_WO = self.table.object_pose(self.root, row.instance).GetAsMatrix4()
            p_O = (inverse(X_WO) @ np.append(X_WG[:3, 3], 1.0))[:3]
            row.grip_error_cm = float(100 * np.linalg.norm(p_O - demo))


def _in_frame(X_WO: RigidTransform | None, pose_and_target) -> np.ndarray:
    """The person's pinch centre (between the thumb and index targets) in the object frame."""
    _, target = pose_and_target
    centre = 0.5 * (target.thumb_W + target.index_W)
    X = X_WO.GetAsMatrix4() if X_WO is not None else np.eye(4)
    return (inverse(X) @ np.append(centre, 1.0))[:3]
