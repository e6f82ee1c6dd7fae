"""`graspdiagram sim` and `graspdiagram bench station`."""

from __future__ import annotations

import sys
from pathlib import Path

from graspdiagram.paths import REPO_DIR


def register(sub, bench_sub) -> None:
    sim = sub.add_parser("sim", help="simulate the station with a short scripted motion")
    sim.add_argument("--arm", choices=["panda", "gen3"], help="override the scenario's arm")
    sim.add_argument("--scenario", type=Path, help="scenario YAML (default: diagrams/<arm>_tabletop.yaml)")
    sim.add_argument("--duration", type=float, default=6.0, help="simulated seconds (default 6)")
    sim.add_argument("--headless", action="store_true", help="no meshcat; run as fast as possible")
    sim.add_argument("--json", type=Path, help="write arm, real_time_factor and port names here")
    sim.set_defaults(func=run_sim)

    bench = bench_sub.add_parser("station", help="real-time factor per arm, camera on/off; grasp trials")
    bench.add_argument("--json", type=Path, required=True)
    bench.add_argument("--arms", nargs="+", default=["panda", "gen3"], choices=["panda", "gen3"])
    bench.add_argument("--runs", type=int, default=3, help="runs per configuration (median reported)")
    bench.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per run")
    bench.add_argument("--grasp-trials", type=int, default=20, help="random box picks per arm (0: skip)")
    bench.add_argument("--seed", type=int, default=0)
    bench.set_defaults(func=run_bench)


def run_sim(args) -> int:
    import time

    from pydrake.geometry import StartMeshcat
    from pydrake.math import RigidTransform
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from graspdiagram.atomic import write_json
    from graspdiagram.control.waypoints import Waypoint, WaypointPlayer
    from graspdiagram.scenario import load_scenario
    from graspdiagram.station import make_station, ports

    path = args.scenario or REPO_DIR / "diagrams" / f"{args.arm or 'panda'}_tabletop.yaml"
    scenario = load_scenario(path)
    if args.arm:
        scenario.arm = args.arm
    meshcat = None
    if not args.headless:
        meshcat = StartMeshcat()
        print(f"meshcat: {meshcat.web_url()}", flush=True)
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
    simulator = Simulator(diagram)
    if meshcat is not None:
        simulator.set_target_realtime_rate(1.0)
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
    print(f"{scenario.arm}: simulated {args.duration:.1f} s in {wall:.1f} s (real-time factor {rtf:.2f})")
    if args.json:
        write_json(args.json, result)
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        if sys.stdin.isatty():
            input(f"replay it at {meshcat.web_url()}; press Enter to quit ")
    return 0


def run_bench(args) -> int:
    from graspdiagram.atomic import write_json
    from graspdiagram.bench.station import bench_station

    result = bench_station(args.arms, args.runs, args.seconds, args.grasp_trials, args.seed)
    write_json(args.json, result)
    for arm in args.arms:
        r = result[arm]
        line = f"{arm}: RTF camera {r['real_time_factor_camera']:.2f}, no camera {r['real_time_factor_no_camera']:.2f}"
        if "grasp_successes" in r:
            line += f", grasps {r['grasp_successes']}/{r['grasp_trials']}"
        print(line)
    print(f"wrote {args.json}")
    return 0
