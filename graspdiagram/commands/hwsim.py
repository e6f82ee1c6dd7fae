"""`graspdiagram hwsim`: the hardware-simulating peer, paced to the wall clock."""

from __future__ import annotations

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
    from graspdiagram.hwsim.pacing import BEHIND, run_paced
    from graspdiagram.hwsim.peer import HwSim
    from graspdiagram.hwsim.process import stop_when_ended
    from graspdiagram.hwsim.world import WORLD_SET_CHANNEL, WORLD_STATE_CHANNEL
    from graspdiagram.scenario import load_scenario

    if args.duration is not None:
        check_range("duration", args.duration, 0, low_open=True)
    out = Output(args.json)
    scenario = load_scenario(args.scenario)
    if args.arm:
        scenario = dataclasses.replace(scenario, arm=args.arm)
    if args.lcm_url is not None:
        scenario = dataclasses.replace(scenario, hardware=dataclasses.replace(scenario.hardware, lcm_url=args.lcm_url))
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
    report = run_paced(simulator, args.duration if args.duration is not None else float("inf"),
                       report=lambda line: print(line, file=sys.stderr), between=peer.world_server.apply)
    t = simulator.get_context().get_time()
    summary = {"arm": scenario.arm, "simulated_s": t, "wall_s": report.wall_s,
               "realtime_factor": report.realtime_factor, "interrupted": report.interrupted,
               "windows_behind": [list(w) for w in report.windows_behind]}
    out.say(f"hwsim ran {t:.1f} s at {report.realtime_factor:.2f}x real time, "
            f"{len(report.windows_behind)} one-second windows below {BEHIND:.2f}x")
    out.write(summary)
    return 0
