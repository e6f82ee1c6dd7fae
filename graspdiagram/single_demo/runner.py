"""A simulated single-demo run: the one single-demo diagram simulated for a whole run while the
world around it (the scripted operator, a person moving the object between attempts) acts.

    runner = SingleDemoRunner(build_single_demo_diagram(scenario, trainer), scenario)
    demo = runner.demonstrate("mug", X_OG)     # the operator's demonstration, played by the supervisor
    training = runner.wait_trained()           # the diagram keeps running while the net trains
    result = runner.attempt("mug", X_WO)       # the person puts the mug at X_WO; the monitor judges

The robot's side is the diagram (built once, never rebuilt); the runner only speaks into the
supervisor's Inbox, moves the object between attempts (setting its pose, as the imitation
session's person does) and advances the simulator until the supervisor answers. Where the
objects live is its world: the diagram's own simulated station, hwsim beside a hardware diagram
in one process (SimulatedWorld), or hwsim in another process over its world channel
(HwsimProcessWorld, paced to real time).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram
from tqdm import tqdm

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import Scenario
from graspdiagram.hwsim.world import FRAMES_AFTER_MOVE_S, HWSIM_STARTUP_S, RemoteWorld
from graspdiagram.single_demo.diagram import TRUE_BODY_POSES, SingleDemoDiagram, build_single_demo_diagram
from graspdiagram.single_demo.monitor import AttemptResult
from graspdiagram.single_demo.operator import demonstration_script
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.single_demo.supervisor import Attempt, Demonstrate, Learn, Phase, SupervisorStatus
from graspdiagram.station import ports
from graspdiagram.station.fault_reset import FaultReset
from graspdiagram.station.objects import object_info
from graspdiagram.station.placement import model_of_instance
from graspdiagram.station.simulator import make_simulator
from graspdiagram.values import Demonstration


@dataclass(frozen=True)
class RunnerConfig:
    step_s: float = 0.1  # simulated seconds between looks at the supervisor
    settle_s: float = 0.2  # after the object is put down
    request_timeout_s: float = 120.0  # simulated seconds a demonstration or an attempt may take
    train_timeout_s: float = 3600.0  # wall seconds training may take


@dataclass
class SimulatedWorld:
    """Where the objects the runner moves live: `station` (a SimStation) inside `diagram`, the
    diagram the runner simulates. Default: the single-demo diagram's own simulated station; in
    a rehearsal in one process, hwsim's station beside the hardware diagram (rehearsal.py)."""

    diagram: Diagram
    station: Diagram
    paced = False  # simulated as fast as it goes (everything in it is simulated)
    frames_s = 0.0  # the camera sees a moved object at once
    startup_s = 10.0  # simulated s for the streams to start and the world to be ready

    def ready(self) -> bool:
        return True

    def object_pose(self, root, instance: str) -> RigidTransform:
        return self.station.object_pose(self.station.GetMyContextFromRoot(root), instance)

    def put(self, root, instance: str, X_WO: RigidTransform) -> None:
        self.station.set_object_pose(self.station.GetMyMutableContextFromRoot(root), instance, X_WO)

    def arrived(self, instance: str, X_WO: RigidTransform) -> bool:
        return True

    def refresh(self, root) -> None:
        """Nothing to bring in: the judge reads the plant's poses through the diagram."""


@dataclass
class HwsimProcessWorld:
    """hwsim in another process, reached over its world channel (hwsim/world.py): the runner
    simulates the hardware diagram alone and feeds the monitor the judged object's true pose
    (index 0 of `true_body_poses`: build the diagram with judged_body=0)."""

    diagram: Diagram
    remote: RemoteWorld
    instance: str
    paced = True  # in real time: hwsim runs against the wall clock
    frames_s = FRAMES_AFTER_MOVE_S  # an attempt on an older frame servos to where the object was
    startup_s = HWSIM_STARTUP_S

    def ready(self) -> bool:
        return self.instance in self.remote.poses

    def object_pose(self, root, instance: str) -> RigidTransform:
        return self.remote.object_pose(instance)

    def put(self, root, instance: str, X_WO: RigidTransform) -> None:
        self.remote.request({instance: X_WO})

    def arrived(self, instance: str, X_WO: RigidTransform) -> bool:
        return self.remote.arrived(instance, X_WO)

    def refresh(self, root) -> None:
        if self.instance in self.remote.poses:
            self.diagram.GetInputPort(TRUE_BODY_POSES).FixValue(
                root, AbstractValue.Make([self.remote.poses[self.instance]]))


class SingleDemoRunner:
    """Runs demonstrations and attempts on one built single-demo diagram in its world."""

    def __init__(self, built: SingleDemoDiagram, scenario: Scenario, config: RunnerConfig = RunnerConfig(),
                 watched: bool = False, world: SimulatedWorld | HwsimProcessWorld | None = None):
        self.built, self.scenario, self.config, self.watched = built, scenario, config, watched
        self.world = world or SimulatedWorld(built.diagram, built.station)
        self.simulator = make_simulator(self.world.diagram, scenario, watched=watched)
        self.realtime_rate = 1.0 if self.world.paced else self.simulator.get_target_realtime_rate()
        self.simulator.set_target_realtime_rate(self.realtime_rate)
        self.root = self.simulator.get_mutable_context()
        self._diagram_context = (self.root if self.world.diagram is built.diagram
                                 else built.diagram.GetMyContextFromRoot(self.root))
        self._resets = FaultReset(built.diagram, self._diagram_context)
        self.simulator.Initialize()

    @property
    def time(self) -> float:
        return self.root.get_time()

    @property
    def status(self) -> SupervisorStatus:
        return self.built.diagram.GetOutputPort("status").Eval(self._diagram_context)

    @property
    def results(self) -> tuple[AttemptResult, ...]:
        """The monitor's verdicts, one per ended attempt, in order."""
        return self.built.diagram.GetOutputPort("results").Eval(self._diagram_context)

    @property
    def fault(self) -> str:
        return self._resets.fault

    def start(self) -> None:
        """Until the robot's streams flow with no fault and the world is ready (FaultReset), or
        gives up after the world's startup_s."""
        self._resets.until_clear(self._advance, lambda: self.time, self.world.startup_s, ready=self.world.ready,
                                 not_before=self.config.step_s,
                                 not_ready=GraspDiagramError(
                                     "the world reports no object poses",
                                     "start graspdiagram hwsim with the object, on the same LCM bus"))

    def _object_pose(self, instance: str) -> RigidTransform:
        return self.world.object_pose(self.root, instance)

    def _advance(self, seconds: float | None = None) -> None:
        self.world.refresh(self.root)
        self.simulator.AdvanceTo(self.time + (self.config.step_s if seconds is None else seconds))

    def _request(self, request) -> SupervisorStatus:
        """Hands `request` to the supervisor and waits until it is taken; raises on a refusal."""
        taken, refused = self.status.requests, self.status.refusals
        self.built.inbox.say(request)
        while self.status.requests == taken:
            self._advance()
        status = self.status
        if status.refusals > refused:
            raise GraspDiagramError(f"the supervisor refused {type(request).__name__}: {status.message}",
                                    "wait until it is ready (status.phase) and send the request again")
        return status

    def _run_until(self, done, what: str) -> SupervisorStatus:
        end = self.time + self.config.request_timeout_s
        while not done(self.status):
            if self.time >= end:
                raise GraspDiagramError(f"{what} did not finish in {self.config.request_timeout_s:.0f} simulated s "
                                        f"(phase: {self.status.phase.value})", "see the log of graspdiagram.single_demo")
            self._advance()
        return self.status

    def demonstrate(self, instance: str, X_OG: np.ndarray | None = None,
                    camera_height: float = SingleDemoConfig.hover_camera_height,
                    grasp_force: float = SingleDemoConfig.grasp_force, train: bool = True) -> Demonstration:
        """The scripted operator demonstrates the grasp X_OG (default: the object's reference
        grasp) on `instance`; returns the recorded demonstration once training has started (or,
        with train=False, once it is recorded). Its extra["demo_lift_m"] is how far the
        operator's own grasp raised the object."""
        self.start()
        model = model_of_instance(self.scenario, instance)
        if X_OG is None:
            X_OG = object_info(model).X_OG_reference()
            if X_OG is None:
                raise GraspDiagramError(f"object '{model}' has no reference grasp for the scripted operator",
                                        "add reference_grasp to its object.yaml, or pass X_OG")
        X_WO = self._object_pose(instance)
        robot = self.built.station  # the robot's own report of where its hand is
        X_WG_now = robot.GetOutputPort(ports.EE_POSE).Eval(robot.GetMyContextFromRoot(self.root))
        script = demonstration_script(X_WO, X_OG, X_WG_now, robot.X_GC, camera_height, robot.arm.max_width,
                                      grasp_force)
        z_rest = X_WO.translation()[2]
        self._request(Demonstrate(object_info(model).name, script, train=train))
        lift = 0.0
        while self.status.phase == Phase.DEMONSTRATE:
            self._advance()
            lift = max(lift, self._object_pose(instance).translation()[2] - z_rest)
        status = self.status
        if status.phase != (Phase.TRAIN if train else Phase.WAIT_DEMO):
            raise GraspDiagramError(f"the demonstration ended in '{status.phase.value}': {status.message}",
                                    "see the log of graspdiagram.single_demo")
        demo = status.demonstration
        demo.extra["demo_lift_m"] = float(lift)
        return demo

    def learn(self, demo: Demonstration) -> None:
        """Trains on a demonstration recorded elsewhere (the meshcat operator's)."""
        self.start()
        self._request(Learn(demo))

    def wait_trained(self, progress: bool = False) -> dict:
        """Simulates in real time (the robot holding, as it would) until the network is trained
        and the arm is back at the start pose; returns the training record. Raises where the
        supervisor turned the network down (its message says why)."""
        trainer, wall_end = self.built.trainer, time.monotonic() + self.config.train_timeout_s
        self.simulator.set_target_realtime_rate(0.0)  # paced by the sleeps below
        with tqdm(total=100, desc="training", unit="%", disable=not progress, mininterval=1.0) as bar:
            while self.status.phase == Phase.TRAIN:
                if time.monotonic() > wall_end:
                    raise GraspDiagramError(f"training took over {self.config.train_timeout_s:.0f} s",
                                            "train fewer iterations (--iterations)")
                # Paced by sleeping, not by the simulator's real-time rate: a sleep lets the
                # training thread have the interpreter (the simulator's pacing would hold it).
                step_end = time.monotonic() + self.config.step_s
                self._advance()
                time.sleep(max(0.0, step_end - time.monotonic()))
                done = int(100 * trainer.progress)
                if done > bar.n:
                    bar.set_postfix(loss=f"{trainer.loss:.4f}" if trainer.loss is not None else "-", refresh=False)
                    bar.update(done - bar.n)
        self.simulator.set_target_realtime_rate(self.realtime_rate)
        status = self._run_until(lambda s: s.phase != Phase.RETURN, "the return to the start pose")
        if status.phase != Phase.READY:
            raise GraspDiagramError(status.message, "demonstrate again")
        return status.training

    def place(self, instance: str, X_WO: RigidTransform) -> None:
        """The person puts the object at X_WO (at rest) and lets it settle."""
        self.world.put(self.root, instance, X_WO)
        end = self.time + self.config.request_timeout_s
        while not self.world.arrived(instance, X_WO):
            if self.time >= end:
                raise GraspDiagramError(f"the world did not put {instance!r} at {X_WO.translation().round(3).tolist()}",
                                        "check that graspdiagram hwsim runs on the same LCM bus")
            self._advance()
        self._advance(self.config.settle_s + self.world.frames_s)

    def attempt(self, instance: str | None = None, X_WO: RigidTransform | None = None) -> AttemptResult:
        """One attempt (after the person puts `instance` at X_WO, where given); its verdict."""
        if X_WO is not None:
            self.place(instance, X_WO)
        self._request(Attempt())
        # The supervisor leaves ATTEMPT on the monitor's verdict, then returns to the start pose.
        self._run_until(lambda s: s.phase not in (Phase.ATTEMPT, Phase.RETURN),
                        "the attempt and the return to the start pose")
        return self.results[-1]


def record_demonstration(scenario: Scenario, instance: str, config: SingleDemoConfig = SingleDemoConfig(),
                         X_OG: np.ndarray | None = None) -> Demonstration:
    """Only the demonstration (no training): the single-demo diagram, run until the operator's
    demonstration is recorded."""
    runner = SingleDemoRunner(build_single_demo_diagram(scenario, config=config, instance=instance), scenario)
    return runner.demonstrate(instance, X_OG, config.hover_camera_height, config.grasp_force, train=False)
