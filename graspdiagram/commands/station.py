"""`graspdiagram sim` and `graspdiagram bench station`."""

from __future__ import annotations

import sys
from pathlib import Path

from graspdiagram.bench.sets import grasp_sets
from graspdiagram.commands.options import (
    Output,
    add_arm_option,
    add_json_option,
    add_scenario_option,
    add_scaleout_options,
    add_set_option,
    check_range,
    scaleout_from,
)
from graspdiagram.paths import REPO_DIR


def register(sub, bench_sub) -> None:
    sim = sub.add_parser("sim", help="simulate the station with a short scripted motion")
    add_arm_option(sim)
    sim.add_argument("--scenario", type=Path, help="scenario YAML (default: diagrams/<arm>_tabletop.yaml)")
    sim.add_argument("--duration", type=float, default=6.0, help="simulated seconds (default 6)")
    sim.add_argument("--headless", action="store_true", help="no meshcat; run as fast as possible")
    add_json_option(sim, "arm, real_time_factor and port names")
    sim.set_defaults(func=run_sim)

    bench = bench_sub.add_parser("station", help="real-time factor per arm, camera on/off; grasp trials")
    add_json_option(bench, "the results", required=True)
    add_arm_option(bench, several=True)
    add_set_option(bench, {n: s.set for n, s in grasp_sets("station").items()})
    add_scenario_option(bench, "the default scenario; its arm is replaced by each --arm")
    bench.add_argument("--runs", type=int, default=3, help="runs per configuration (median reported)")
    bench.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per run")
    bench.add_argument("--grasp-trials", type=int, default=20, help="random picks per arm (0: skip)")
    bench.add_argument("--seed", type=int, default=0, help="first trial seed, counted from the set's first")
    bench.add_argument("--objects", nargs="+", help="objects to pick in turn (default: the set's; makes the set external)")
    add_scaleout_options(bench, "grasp trial")
    bench.set_defaults(func=run_bench)


def run_sim(args) -> int:
    import time

    from pydrake.geometry import StartMeshcat
    from pydrake.math import RigidTransform
    from pydrake.systems.framework import DiagramBuilder

    from graspdiagram.control.waypoints import Waypoint, WaypointPlayer
    from graspdiagram.scenario import load_scenario
    from graspdiagram.station import ports
    from graspdiagram.station.factory import make_station
    from graspdiagram.station.simulator import make_simulator

    check_range("duration", args.duration, 0, low_open=True)
    out = Output(args.json)
    path = args.scenario or REPO_DIR / "diagrams" / f"{args.arm or 'panda'}_tabletop.yaml"
    scenario = load_scenario(path)
    if args.arm:
        scenario.arm = args.arm
    meshcat = None
    if not args.headless:
        meshcat = StartMeshcat()
        out.say(f"meshcat: {meshcat.web_url()}")
    station = make_station(scenario, meshcat=meshcat)
    builder = DiagramBuilder()
    builder.AddSystem(station)
    X0 = station.GetOutputPort(ports.EE_POSE).Eval(station.CreateDefaultContext())
    moved = RigidTransform(X0.rotation(), X0.translation() + [0.05, 0.08, -0.08])
    quarter, w = args.duration / 4, station.arm.max_width
    # Move, open, close, return.
    player = builder.AddSystem(WaypointPlayer([
        Waypoint(quarter, moved, 0.0), Waypoint(quarter, moved, w),
        Waypoint(quarter, moved, 0.0), Waypoint(quarter, X0, 0.0),
    ]))
    builder.Connect(player.GetOutputPort(ports.EE_POSE_COMMAND), station.GetInputPort(ports.EE_POSE_COMMAND))
    builder.Connect(player.GetOutputPort(ports.GRIPPER_COMMAND), station.GetInputPort(ports.GRIPPER_COMMAND))
    diagram = builder.Build()
    simulator = make_simulator(diagram, scenario, watched=meshcat is not None)
    if meshcat is not None:
        meshcat.StartRecording()
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(args.duration)
    wall = time.perf_counter() - start
    rtf = args.duration / wall
    context = station.GetMyContextFromRoot(simulator.get_context())
    result = {
        "arm": scenario.arm,
        "scenario": str(path),
        "sim_seconds": args.duration,
        "wall_seconds": wall,
        "real_time_factor": rtf,
        "ports": {
            "inputs": [station.get_input_port(i).get_name() for i in range(station.num_input_ports())],
            "outputs": [station.get_output_port(i).get_name() for i in range(station.num_output_ports())],
        },
        "final_ee_position": station.GetOutputPort(ports.EE_POSE).Eval(context).translation(),
        "gripper_state": station.GetOutputPort(ports.GRIPPER_STATE).Eval(context),
    }
    out.say(f"{scenario.arm}: simulated {args.duration:.1f} s in {wall:.1f} s (real-time factor {rtf:.2f})")
    out.write(result)
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        if sys.stdin.isatty():
            input(f"replay it at {meshcat.web_url()}; press Enter to quit ")
    return 0


def run_bench(args) -> int:
    from graspdiagram.bench.provenance import RunRecord

    record = RunRecord()
    check_range("runs", args.runs, 1)
    check_range("seconds", args.seconds, 0, low_open=True)
    check_range("grasp-trials", args.grasp_trials, 0)
    from graspdiagram.bench.sets import choose_set
    from graspdiagram.bench.station import GRASP_SETS, bench_station
    from graspdiagram.scaleout import open_pool
    from graspdiagram.scenario import scenario_from

    chosen = choose_set(GRASP_SETS, args.set, args.seed, args.grasp_trials, args.objects)
    out = Output(args.json)
    scaleout = scaleout_from(args, out, ignore=("runs", "seconds"))  # RTF options never change a grasp row
    out.say(chosen.set.announce())
    base = scenario_from(args.scenario)
    with open_pool(scaleout) as pool:
        result = bench_station(base, args.arms, chosen, args.runs, args.seconds, args.grasp_trials, pool)
        result["run"] = record.finish({"arms": args.arms, "runs": args.runs, "sim_seconds": args.seconds,
                                       "grasp_trials": args.grasp_trials, "first_seed": chosen.seeds.start,
                                       "objects": chosen.objects}, base, args.scenario)
        _say_station(out, args.arms, result)
        out.write(result)
    return 0


def _say_station(out: Output, arms: list[str], result: dict) -> None:
    for arm in arms:
        r = result[arm]
        line = f"{arm}: RTF camera {r['real_time_factor_camera']:.2f}, no camera {r['real_time_factor_no_camera']:.2f}"
        if "grasp_successes" in r:
            line += f", grasps {r['grasp_successes']}/{r['grasp_trials']}"
        out.say(line)
