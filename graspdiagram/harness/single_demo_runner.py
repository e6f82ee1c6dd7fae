"""A simulated single-demo run: the one single-demo diagram simulated for a whole run while the
world around it (the scripted operator, a person moving the object between attempts) acts.

    runner = SingleDemoRunner(build_single_demo_diagram(scenario, trainer), scenario)
    demo = runner.demonstrate("mug", X_OG)     # the operator's demonstration, played by the supervisor
    training = runner.wait_trained()           # the diagram keeps running while the net trains
    result = runner.attempt("mug", X_WO)       # the person puts the mug at X_WO; the judge's verdict

The robot's side is the diagram (built once, never rebuilt); the runner only speaks into the
supervisor's Inbox, moves the object between attempts (setting its pose, as the imitation
session's person does) and advances the simulator until the supervisor answers. Where the
objects live is its world (harness/world.py): the diagram's own simulated station, hwsim beside
a hardware diagram in one process (SimulatedWorld), or hwsim in another process over its world
channel (HwsimProcessWorld, paced to real time).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from tqdm import tqdm

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import Scenario
from graspdiagram.harness.operator import demonstration_script
from graspdiagram.harness.world import SimulatedWorld, World
from graspdiagram.single_demo.diagram import SingleDemoDiagram, build_single_demo_diagram
from graspdiagram.control.servo import Phase as ServoPhase
from graspdiagram.control.servo import ServoStatus
from graspdiagram.single_demo.monitor import AttemptResult
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.single_demo.supervisor import Attempt, Demonstrate, Learn, Phase, SupervisorStatus
from graspdiagram.station import ports
from graspdiagram.station.fault_reset import FaultReset
from graspdiagram.station.grasp_check import GraspOutcome, PickSamples, judge_pick, object_heights
from graspdiagram.station.objects import object_info
from graspdiagram.station.placement import model_of_instance
from graspdiagram.station.simulator import make_simulator
from graspdiagram.values import Demonstration


@dataclass
class JudgedAttempt:
    """An attempt as the judge saw it on the world's true poses, and as the robot saw it."""

    robot: AttemptResult  # the monitor's verdict (the gripper's height and width)
    outcome: GraspOutcome  # the judge's

    @property
    def success(self) -> bool:
        return self.outcome.success

    def as_dict(self) -> dict:
        robot = self.robot.as_dict()
        failed = self.robot.phase == ServoPhase.FAILED.value
        return {
            "success": self.outcome.success,
            "reason": robot["reason"] if failed and not self.outcome.success else self.outcome.reason,
            **{k: robot[k] for k in ("phase", "servo_seconds", "sim_seconds", "wall_seconds")},
            "robot_verdict": robot["reason"],
            **{k: v for k, v in self.outcome.as_dict().items() if k not in ("success", "reason")},
        }


@dataclass(frozen=True)
class RunnerConfig:
    step_s: float = 0.1  # simulated seconds between looks at the supervisor
    settle_s: float = 0.2  # after the object is put down
    request_timeout_s: float = 120.0  # simulated seconds a demonstration or an attempt may take
    train_timeout_s: float = 3600.0  # wall seconds training may take


class SingleDemoRunner:
    """Runs demonstrations and attempts on one built single-demo diagram in its world."""

    def __init__(self, built: SingleDemoDiagram, scenario: Scenario, config: RunnerConfig = RunnerConfig(),
                 watched: bool = False, world: World | None = None, diagram=None):
        """`diagram`: the diagram to simulate where it is not the robot's own (a rehearsal's,
        holding hwsim beside the hardware diagram); `world`: where the object lies (default:
        the robot's own simulated station)."""
        self.built, self.scenario, self.config, self.watched = built, scenario, config, watched
        self.world = world or SimulatedWorld(built.station)
        simulated = diagram if diagram is not None else built.diagram
        self.simulator = make_simulator(simulated, scenario, watched=watched)
        self.realtime_rate = scenario.hardware.time_scale if self.world.paced else self.simulator.get_target_realtime_rate()
        self.simulator.set_target_realtime_rate(self.realtime_rate)
        self.root = self.simulator.get_mutable_context()
        self._diagram_context = (self.root if simulated is built.diagram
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

    def _run_until(self, done, what: str, watch=None) -> SupervisorStatus:
        """Advances until done(status); `watch()` after every step (the judge's samples)."""
        end = self.time + self.config.request_timeout_s
        while not done(self.status):
            if self.time >= end:
                raise GraspDiagramError(f"{what} did not finish in {self.config.request_timeout_s:.0f} simulated s "
                                        f"(phase: {self.status.phase.value})", "see the log of graspdiagram.single_demo")
            self._advance()
            if watch is not None:
                watch()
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
        supervisor turned the network down (its message says why). In a simulation the
        training's result comes out TRAINING_LATENCY_S after it was asked, or once it is done
        if it takes longer (the diagram then waits for it)."""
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
        self.world.put(self.root, {instance: X_WO})
        end = self.time + self.config.request_timeout_s
        while not self.world.arrived({instance: X_WO}):
            if self.time >= end:
                raise GraspDiagramError(f"the world did not put {instance!r} at {X_WO.translation().round(3).tolist()}",
                                        "check that graspdiagram hwsim runs on the same LCM bus")
            self._advance()
        self._advance(self.config.settle_s + self.world.frames_s)

    def _robot_out(self, port: str):
        robot = self.built.station
        return robot.GetOutputPort(port).Eval(robot.GetMyContextFromRoot(self.root))

    def _heights(self) -> dict[str, float]:
        return object_heights({name: self.world.object_pose(self.root, name) for name in self.world.objects})

    def attempt(self, instance: str, X_WO: RigidTransform | None = None) -> JudgedAttempt:
        """One attempt on `instance` (after the person puts it at X_WO, where given), judged on
        the world's true poses (station/grasp_check.py) through the servo's close, lift and hold;
        with the robot's own verdict beside it."""
        if X_WO is not None:
            self.place(instance, X_WO)
        model = model_of_instance(self.scenario, instance)
        samples = PickSamples(instance, rest=self._heights())
        executed: list[np.ndarray] = []  # X_OG when the lift starts

        def watch():
            servo: ServoStatus = self.built.diagram.GetOutputPort("servo_status").Eval(self._diagram_context)
            if servo.phase not in (ServoPhase.CLOSE, ServoPhase.LIFT, ServoPhase.DONE):
                return
            samples.sample(self.time, self._heights(), float(self._robot_out(ports.GRIPPER_STATE)[0]))
            if not executed and servo.phase is ServoPhase.LIFT:  # the robot's hand in the object's true frame
                X_WO_now = self.world.object_pose(self.root, instance)
                executed.append(X_WO_now.inverse().multiply(self._robot_out(ports.EE_POSE)).GetAsMatrix4())

        self._request(Attempt())
        # The supervisor leaves ATTEMPT on the monitor's verdict, then returns to the start pose.
        self._run_until(lambda s: s.phase is not Phase.ATTEMPT, "the attempt", watch)
        robot = self.results[-1]
        outcome = judge_pick(samples, X_OG_executed=executed[0] if executed else None,
                             X_OG_reference=object_info(model).X_OG_reference())
        self._run_until(lambda s: s.phase is not Phase.RETURN, "the return to the start pose")
        return JudgedAttempt(robot, outcome)


def record_demonstration(scenario: Scenario, instance: str, config: SingleDemoConfig = SingleDemoConfig(),
                         X_OG: np.ndarray | None = None) -> Demonstration:
    """Only the demonstration (no training): the single-demo diagram, run until the operator's
    demonstration is recorded."""
    runner = SingleDemoRunner(build_single_demo_diagram(scenario, config=config), scenario)
    return runner.demonstrate(instance, X_OG, config.hover_camera_height, config.grasp_force, train=False)
