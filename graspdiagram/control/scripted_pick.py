"""A scripted top-down pick in the simulated station, judged by the grasp-outcome check."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.control.waypoints import WaypointPlayer, nearest_grasp_flip, pick_waypoints
from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import Scenario
from graspdiagram.station import ports
from graspdiagram.station.factory import make_station
from graspdiagram.station.grasp_check import GraspOutcome, PickSamples, judge_pick, object_heights
from graspdiagram.station.objects import object_info
from graspdiagram.station.placement import model_of_instance
from graspdiagram.station.simulator import make_simulator


@dataclass
class PickResult:
    outcome: GraspOutcome
    sim_seconds: float
    wall_seconds: float


def run_scripted_pick(
    scenario: Scenario,
    target: str,
    X_OG: np.ndarray | None = None,
    meshcat=None,
    sample_period: float = 0.05,
    force: float = 40.0,
) -> PickResult:
    """Picks scenario object instance `target` with grasp X_OG (default: its reference grasp)."""
    model = model_of_instance(scenario, target)
    station = make_station(scenario, meshcat=meshcat)
    X_OG_ref = object_info(model).X_OG_reference()
    if X_OG is None:
        if X_OG_ref is None:
            raise GraspDiagramError(f"object '{target}' has no reference grasp", "pass X_OG, or add an object.yaml with reference_grasp")
        X_OG = X_OG_ref
    # Build once to read the initial poses, then add the player.
    builder = DiagramBuilder()
    builder.AddSystem(station)
    probe = station.CreateDefaultContext()
    X_WO0 = station.object_pose(probe, target)
    X_WG0 = station.GetOutputPort(ports.EE_POSE).Eval(probe)
    X_WG_grasp = nearest_grasp_flip(X_WO0.multiply(RigidTransform(X_OG)), X_WG0)
    player = builder.AddSystem(
        WaypointPlayer(pick_waypoints(X_WG0, X_WG_grasp, station.arm.max_width, force), start_time=0.5)
    )
    builder.Connect(player.GetOutputPort(ports.EE_POSE_COMMAND), station.GetInputPort(ports.EE_POSE_COMMAND))
    builder.Connect(player.GetOutputPort(ports.GRIPPER_COMMAND), station.GetInputPort(ports.GRIPPER_COMMAND))
    diagram = builder.Build()
    simulator = make_simulator(diagram, scenario)
    context = simulator.get_mutable_context()
    station_context = station.GetMyContextFromRoot(context)
    simulator.Initialize()
    # Let objects settle before judging heights.
    simulator.AdvanceTo(0.5)
    def heights() -> dict[str, float]:
        return object_heights({name: station.object_pose(station_context, name) for name in station.objects})

    samples = PickSamples(target, rest=heights())
    closed_at = player.segment_end("close")
    X_OG_executed = None
    start = time.perf_counter()
    t = context.get_time()
    while t < player.end_time() - 1e-9:
        t = min(t + sample_period, player.end_time())
        simulator.AdvanceTo(t)
        X_WO = station.object_pose(station_context, target)
        width = station.GetOutputPort(ports.GRIPPER_STATE).Eval(station_context)[0]
        if X_OG_executed is None and t >= closed_at - 1e-9:
            X_WG = station.GetOutputPort(ports.EE_POSE).Eval(station_context)
            X_OG_executed = X_WO.inverse().multiply(X_WG).GetAsMatrix4()
        if t >= closed_at:
            samples.sample(t, heights(), width)
    wall = time.perf_counter() - start
    outcome = judge_pick(samples, X_OG_executed=X_OG_executed, X_OG_reference=X_OG_ref)
    return PickResult(outcome, player.end_time(), wall)
