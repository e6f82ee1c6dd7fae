"""`graspdiagram bench station`: real-time factor per arm, with and without the wrist camera,
and scripted grasp-and-lift success over random placements of the set's objects (SETS), one
job per trial (graspdiagram.scaleout: in-process or on Ray)."""

from __future__ import annotations

import dataclasses
import time

from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from tqdm import tqdm

from graspdiagram.bench.common import grip_errors, grip_summary, median
from graspdiagram.bench.sets import Chosen, grasp_sets
from graspdiagram.control.scripted_pick import run_scripted_pick
from graspdiagram.control.waypoints import Waypoint, WaypointPlayer
from graspdiagram.scaleout import Job, Pool, in_process
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario, without_cameras
from graspdiagram.station import ports
from graspdiagram.station.factory import make_station
from graspdiagram.station.simulator import make_simulator

GRASP_SETS = grasp_sets("station")
SETS = tuple(s.set for s in GRASP_SETS.values())


def _rtf_once(base: Scenario, arm: str, camera: bool, sim_seconds: float) -> float:
    """Real-time factor of the station running a scripted motion (no viewer)."""
    scenario = dataclasses.replace(base, arm=arm, objects=[ObjectPlacement("small_box", pose=Pose([0.5, 0.0, 0.0]))])
    if not camera:
        scenario = without_cameras(scenario)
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
    simulator = make_simulator(diagram, scenario)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(sim_seconds)
    return sim_seconds / (time.perf_counter() - start)


def grasp_trial(base: Scenario, arm: str, name: str, seed: int) -> dict:
    """One scripted pick of `name` at the random placement of `seed` (a job: its row)."""
    scenario = without_cameras(dataclasses.replace(
        base, arm=arm, objects=[ObjectPlacement(name)], placement=RandomPlacement(seed=seed)))
    outcome = run_scripted_pick(scenario, name).outcome.as_dict()
    return {"seed": seed, "object": name, **outcome, **grip_errors(outcome)}


def grasp_jobs(arm: str, trials: int, chosen: Chosen) -> list[Job]:
    """Trial i picks object i mod len(objects) with placement seed chosen.seeds[i]."""
    return [Job(f"{arm}-{i:05d}", (arm, chosen.objects[i % len(chosen.objects)], chosen.seeds[i]))
            for i in range(trials)]


def grasp_summary(rows: list[dict]) -> dict:
    successes = sum(r["success"] for r in rows)
    return {"grasp_trials": len(rows), "grasp_successes": successes, "grasp_success_rate": successes / max(len(rows), 1),
            **grip_summary(rows), "grasp_rows": rows}


def bench_station(base: Scenario, arms: list[str], chosen: Chosen, runs: int = 3, sim_seconds: float = 4.0,
                  trials: int = 20, pool: Pool | None = None) -> dict:
    """Each arm in `base` (the scenario's table and Drake configs), its objects replaced. The
    real-time factors are timed here, one run at a time; the grasp trials of every arm are
    `pool`'s jobs (default: in-process)."""
    pool = pool or in_process()
    wrist = base.wrist_camera
    out = {"set": chosen.set.as_json(), "sim_seconds_per_run": sim_seconds,
           "runs": runs, "camera": {"width": wrist.width, "height": wrist.height, "fps": wrist.fps} if wrist else None,
           "objects": list(chosen.objects), "seeds": [chosen.seeds.start, chosen.seeds.stop - 1]}
    for arm in arms:
        with_cam = [_rtf_once(base, arm, True, sim_seconds) for _ in tqdm(range(runs), desc=f"{arm} RTF camera")]
        without = [_rtf_once(base, arm, False, sim_seconds) for _ in tqdm(range(runs), desc=f"{arm} RTF no camera")]
        out[arm] = {
            "real_time_factor_camera": median(with_cam),
            "real_time_factor_no_camera": median(without),
            "real_time_factor_camera_runs": with_cam,
            "real_time_factor_no_camera_runs": without,
        }
    jobs = [job for arm in arms for job in grasp_jobs(arm, trials, chosen)]
    rows = pool.map(grasp_trial, jobs, shared=base, journal="grasps", desc="grasp trials")
    for k, arm in enumerate(arms) if trials > 0 else ():
        out[arm].update(grasp_summary(rows[k * trials:(k + 1) * trials]))
    out.update(pool.describe())
    return out
