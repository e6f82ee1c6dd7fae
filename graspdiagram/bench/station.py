"""`graspdiagram bench station`: real-time factor per arm, with and without the wrist camera,
and grasp-and-lift success over random box placements."""

from __future__ import annotations

import time

from tqdm import tqdm

from graspdiagram.bench.common import machine_info, median
from graspdiagram.control.scripted_pick import run_scripted_pick
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario


def _rtf_once(arm: str, camera: bool, sim_seconds: float) -> float:
    """Real-time factor of the station running a scripted motion (no viewer)."""
    from pydrake.math import RigidTransform
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from graspdiagram.control.waypoints import Waypoint, WaypointPlayer
    from graspdiagram.station import make_station, ports

    scenario = Scenario(arm=arm, objects=[ObjectPlacement("small_box", pose=Pose([0.5, 0.0, 0.0]))])
    scenario.camera.enabled = camera
    station = make_station(scenario)
    builder = DiagramBuilder()
    builder.AddSystem(station)
    X0 = station.GetOutputPort(ports.EE_POSE).Eval(station.CreateDefaultContext())
    moved = RigidTransform(X0.rotation(), X0.translation() + [0.08, 0.08, -0.1])
    w = station.arm.max_width
    player = builder.AddSystem(WaypointPlayer([
        Waypoint(sim_seconds / 4, moved, w), Waypoint(sim_seconds / 4, moved, 0.0),
        Waypoint(sim_seconds / 4, X0, 0.0), Waypoint(sim_seconds / 4, X0, w),
    ]))
    builder.Connect(player.GetOutputPort(ports.EE_POSE_COMMAND), station.GetInputPort(ports.EE_POSE_COMMAND))
    builder.Connect(player.GetOutputPort(ports.GRIPPER_COMMAND), station.GetInputPort(ports.GRIPPER_COMMAND))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(sim_seconds)
    return sim_seconds / (time.perf_counter() - start)


def grasp_trials(arm: str, trials: int, seed: int, progress: bool = True) -> dict:
    """Scripted top-down picks of a box at `trials` random placements (position and yaw)."""
    rows = []
    for i in tqdm(range(trials), desc=f"{arm} grasps", disable=not progress):
        scenario = Scenario(arm=arm, objects=[ObjectPlacement("small_box")], placement=RandomPlacement(seed=seed + i))
        scenario.camera.enabled = False
        result = run_scripted_pick(scenario, "small_box")
        rows.append({"seed": seed + i, **result.outcome.as_dict()})
    successes = sum(r["success"] for r in rows)
    return {"grasp_trials": trials, "grasp_successes": successes, "grasp_success_rate": successes / max(trials, 1),
            "grasp_position_error_median": median(r["position_error"] for r in rows), "grasp_rows": rows}


def bench_station(arms: list[str], runs: int = 3, sim_seconds: float = 4.0, trials: int = 20, seed: int = 0) -> dict:
    out = {"machine": machine_info(), "sim_seconds_per_run": sim_seconds, "runs": runs,
           "camera": {"width": 640, "height": 480, "fps": 10.0}}
    for arm in arms:
        with_cam = [_rtf_once(arm, True, sim_seconds) for _ in tqdm(range(runs), desc=f"{arm} RTF camera")]
        without = [_rtf_once(arm, False, sim_seconds) for _ in tqdm(range(runs), desc=f"{arm} RTF no camera")]
        out[arm] = {
            "real_time_factor_camera": median(with_cam),
            "real_time_factor_no_camera": median(without),
            "real_time_factor_camera_runs": with_cam,
            "real_time_factor_no_camera_runs": without,
        }
        if trials > 0:
            out[arm].update(grasp_trials(arm, trials, seed))
    return out
