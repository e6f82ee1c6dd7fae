"""`graspdiagram hwsim`: the hardware-simulating peer, paced to the wall clock (at the scenario's
hardware.time_scale: 1.0 is real time, less slows a rehearsal down)."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

from graspdiagram.commands.options import add_arm_option, add_json_option, check_range


def register(sub, bench_sub) -> None:
    hwsim = sub.add_parser("hwsim", help="simulate the arm, gripper and cameras behind their LCM driver messages")
    hwsim.add_argument("--scenario", type=Path, metavar="FILE", required=True,
                       help="scenario YAML (its hardware: section names the bus, channels and rules)")
    add_arm_option(hwsim)
    hwsim.add_argument("--lcm-url", default=None, help="LCM URL (default: the scenario's hardware.lcm_url)")
    hwsim.add_argument("--duration", type=float, default=None, help="simulated seconds (default: until interrupted)")
    hwsim.add_argument("--parent-pid", type=int, default=None,
                       help="stop (as on Ctrl-C, writing the report) once this process has ended: a rehearsal that "
                            "starts hwsim as its child passes its own, so no hwsim outlives it")
    add_json_option(hwsim, "the real-time report")
    hwsim.set_defaults(func=run_hwsim)


def run_hwsim(args) -> int:
    import dataclasses

    from pydrake.systems.analysis import Simulator

    from graspdiagram.commands.options import Output
    from graspdiagram.hwsim.pacing import BEHIND, PacingReport, run_paced
    from graspdiagram.hwsim.peer import HwSim
    from graspdiagram.hwsim.process import stop_when_ended
    from graspdiagram.hwsim.startup import through_first_frames
    from graspdiagram.hwsim.world import WORLD_SET_CHANNEL, WORLD_STATE_CHANNEL
    from graspdiagram.errors import ScenarioError
    from graspdiagram.scenario import load_scenario
    from graspdiagram.station.hardware.clock import WALL

    if args.duration is not None:
        check_range("duration", args.duration, 0, low_open=True)
    out = Output(args.json)
    scenario = load_scenario(args.scenario)
    if args.arm:
        scenario = dataclasses.replace(scenario, arm=args.arm)
    if args.lcm_url is not None:
        scenario = dataclasses.replace(scenario, hardware=dataclasses.replace(scenario.hardware, lcm_url=args.lcm_url))
    hardware = scenario.hardware
    if hardware.clock != WALL:  # the other process cannot read this one's simulated time
        raise ScenarioError(f"hardware.clock: {hardware.clock} is for hwsim and the station in one simulator",
                            f"run graspdiagram hwsim with hardware.clock: {WALL} (slow it with hardware.time_scale)")
    peer = HwSim(scenario)
    channels = peer.channels
    out.say(f"hwsim {scenario.arm}: commands on {channels.arm_command}, {channels.gripper_command}; status on "
            f"{channels.arm_status}, {channels.gripper_status}; cameras on "
            f"{', '.join(channels.camera(n) for n in scenario.cameras) or 'none'}; bus {scenario.hardware.lcm_url or 'default udpm'}; "
            f"world (rehearsals only) on {WORLD_STATE_CHANNEL}, {WORLD_SET_CHANNEL}")
    simulator = Simulator(peer)
    simulator.Initialize()
    # Ctrl-C and SIGTERM stop it cleanly (the report written), also where SIGINT came in ignored
    # (a background job of a non-interactive shell inherits SIGINT ignored)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    if args.parent_pid is not None:
        stop_when_ended(args.parent_pid)
    try:
        through_first_frames(simulator, peer)  # the renderer's start, before the arm's status flows
        interrupted = False
    except KeyboardInterrupt:  # stopped during its start: the report says so, nothing paced
        interrupted = True
    started = []

    def between(context):
        peer.world_server.apply(context)
        if not started:  # after the first step: what a rehearsal (or a test) may wait for
            started.append(context.get_time())
            out.say(f"hwsim running at {hardware.time_scale:.2f}x real time")

    if interrupted:
        report = PacingReport(rate=hardware.time_scale, interrupted=True)
    else:
        report = run_paced(simulator, args.duration if args.duration is not None else float("inf"),
                           report=lambda line: print(line, file=sys.stderr), between=between, rate=hardware.time_scale)
    t = simulator.get_context().get_time()
    summary = {"arm": scenario.arm, "simulated_s": t, "wall_s": report.wall_s, "time_scale": report.rate,
               "realtime_factor": report.realtime_factor, "interrupted": report.interrupted,
               "windows_behind": [list(w) for w in report.windows_behind],
               # the rules it ran by (a bench records them): the limits, relaxed or real
               "limits": {name: getattr(hardware, name) for name in (
                   "command_expiry", "status_age_limit", "gripper_status_age_limit", "camera_age_limit",
                   "rehearsal_age_floor")}}
    out.say(f"hwsim ran {t:.1f} s at {report.realtime_factor:.2f}x real time (target {report.rate:.2f}x), "
            f"{len(report.windows_behind)} one-second (simulated) windows below {BEHIND:.2f} of it")
    out.write(summary)
    # Leave without tearing the diagram down: stopped while a camera frame renders in its worker
    # thread, the teardown joins that worker holding the GIL that the worker's log line waits
    # for, and hwsim never exits (seen on 2 loaded cores). The report is out; the OS closes the rest.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
