"""`graspdiagram driver panda|gen3|realsense`: the bridges that run on the robot computer,
between the hardware station's LCM messages and the vendors' libraries (graspdiagram.drivers).
Channel names, the bus and the command expiry come from a scenario's hardware: section
(--scenario), the same the station uses; flags override them.

`python -m graspdiagram.commands.driver DEVICE ...` runs the same command with only what the
bridges import (drake, numpy, tqdm and the vendor's library): `graspdiagram` loads every
command's dependencies, which an environment built around a vendor library (the Gen3's
kortex_api pins protobuf 3.20) may not hold.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path

from graspdiagram.commands.options import check_range
from graspdiagram.errors import run_command

PANDA_BACKEND_NAMES = ["franky", "pylibfranka", "panda-python"]
RUN_HELP = "seconds to run (default: until interrupted)"


def _common(parser: argparse.ArgumentParser, expiry: bool = True) -> None:
    parser.add_argument("--scenario", type=Path, metavar="FILE", default=None,
                        help="scenario YAML whose hardware: section names the bus and channels (default: the defaults)")
    parser.add_argument("--lcm-url", default=None, help="LCM URL (default: the scenario's hardware.lcm_url, "
                                                        "else udpm://239.255.76.67:7667?ttl=0)")
    if expiry:
        parser.add_argument("--expire-sec", type=float, default=None,
                            help="commands older than this by the wall clock are not executed (default: the "
                                 "scenario's hardware.command_expiry, 0.1 s, as drake-franka-driver's --expire_sec)")
    parser.add_argument("--duration", type=float, default=None, help=RUN_HELP)


def register(sub, bench_sub) -> None:
    driver = sub.add_parser("driver", help="bridge LCM to a real arm or camera (run on the robot computer)")
    which = driver.add_subparsers(dest="device", required=True, metavar="DEVICE")
    panda = which.add_parser(
        "panda", help="Franka Panda / FR3 and Franka Hand over libfranka",
        description="PANDA_COMMAND (lcmt_panda_command, position mode) -> libfranka joint positions; measured "
                    "state -> PANDA_STATUS at 1 kHz; the hand over PANDA_HAND_COMMAND / PANDA_HAND_STATUS. Stale "
                    "commands, or commands for another mode, hold the arm. libfranka's realtime check is set to "
                    "ignore (RealtimeConfig ignore), so the bridge runs without a PREEMPT_RT kernel; on one it "
                    "keeps the 1 kHz loop more reliably. Needs exactly one of franky-control, pylibfranka, "
                    "panda-python installed (they cannot share one process).")
    panda.add_argument("--robot-ip", required=True, help="the robot's FCI address")
    panda.add_argument("--backend", choices=PANDA_BACKEND_NAMES, default="franky",
                       help="libfranka binding: franky (franky-control), pylibfranka, panda-python (default franky)")
    _common(panda)
    panda.set_defaults(func=run_panda)
    gen3 = which.add_parser(
        "gen3", help="Kinova Gen3 and Robotiq 2F-85 over Kortex",
        description="KINOVA_GEN3_COMMAND (lcmt_jaco_command joint velocities) -> Kortex joint speeds; BaseCyclic "
                    "feedback -> KINOVA_GEN3_STATUS; the 2F-85 over ROBOTIQ_2F85_COMMAND / _STATUS. Stale commands "
                    "stop the arm. Needs Kinova's kortex_api wheel (not on PyPI; protobuf 3.20) in its own "
                    "virtual environment.")
    gen3.add_argument("--ip", required=True, help="the arm's address (default Kinova address 192.168.1.10)")
    gen3.add_argument("--username", default="admin")
    gen3.add_argument("--password", default="admin")
    _common(gen3)
    gen3.set_defaults(func=run_gen3)
    realsense = which.add_parser(
        "realsense", help="RealSense colour + aligned depth -> lcmt_image_array",
        description="Colour and depth aligned to it, as lcmt_image_array (RGBA8 + zlib 16-bit mm) on the "
                    "station's camera channel. Needs pyrealsense2.")
    realsense.add_argument("--serial", default="", help="camera serial number (default: the first camera found)")
    realsense.add_argument("--fps", type=int, default=15, help="frame rate (a RealSense mode: 6, 15, 30; default 15)")
    realsense.add_argument("--width", type=int, default=640)
    realsense.add_argument("--height", type=int, default=480)
    realsense.add_argument("--camera", default="wrist", help="the scenario's camera name (channel: prefix + name)")
    realsense.add_argument("--playback", type=Path, default=None, metavar="FILE",
                           help="play a .bag / .db3 recording instead of a live camera (rehearsal)")
    _common(realsense, expiry=False)
    realsense.set_defaults(func=run_realsense)


def _hardware(args, arm: str):
    from graspdiagram.scenario import scenario_from
    from graspdiagram.station.hardware.bus import channels_for, make_lcm

    scenario = scenario_from(args.scenario, arm)
    config = scenario.hardware
    if args.lcm_url is not None:
        config = dataclasses.replace(config, lcm_url=args.lcm_url)
    expiry = getattr(args, "expire_sec", None)
    if expiry is not None:
        check_range("expire-sec", expiry, 0, low_open=True)
        config = dataclasses.replace(config, command_expiry=expiry)
    if args.duration is not None:
        check_range("duration", args.duration, 0, low_open=True)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    return config, channels_for(arm or scenario.arm, config), make_lcm(config)


def _run(lcm, bridge, backend, rate_hz: float, duration, what: str) -> int:
    from graspdiagram.drivers.loop import run_bridge

    print(what, flush=True)
    try:
        ticks = run_bridge(lcm, bridge, rate_hz, duration)
        print(f"stopped after {ticks} cycles")
    except KeyboardInterrupt:
        print("interrupted; stopping the arm")
    finally:
        backend.close()
    return 0


def run_panda(args) -> int:
    from graspdiagram.drivers.franka import open_panda_backend
    from graspdiagram.drivers.panda import PandaBridge, PandaBridgeConfig

    config, channels, lcm = _hardware(args, "panda")
    backend = open_panda_backend(args.backend, args.robot_ip)
    bridge = PandaBridge(lcm, backend, PandaBridgeConfig(channels.arm_command, channels.arm_status,
                                                         channels.gripper_command, channels.gripper_status,
                                                         config.command_expiry))
    return _run(lcm, bridge, backend, backend.rate_hz, args.duration,
                f"panda bridge ({args.backend}, {args.robot_ip}): commands on {channels.arm_command}, "
                f"{channels.gripper_command}; status on {channels.arm_status}, {channels.gripper_status}; "
                f"expiry {config.command_expiry:.3f} s")


def run_gen3(args) -> int:
    from graspdiagram.drivers.gen3 import Gen3Bridge, Gen3BridgeConfig
    from graspdiagram.drivers.kortex import KortexBackend

    config, channels, lcm = _hardware(args, "gen3")
    backend = KortexBackend(args.ip, args.username, args.password)
    bridge = Gen3Bridge(lcm, backend, Gen3BridgeConfig(channels.arm_command, channels.arm_status,
                                                       channels.gripper_command, channels.gripper_status,
                                                       config.command_expiry))
    return _run(lcm, bridge, backend, backend.rate_hz, args.duration,
                f"gen3 bridge ({args.ip}): commands on {channels.arm_command}, {channels.gripper_command}; "
                f"status on {channels.arm_status}, {channels.gripper_status}; expiry {config.command_expiry:.3f} s")


def run_realsense(args) -> int:
    import time

    from graspdiagram.drivers.realsense import RealSenseBridge, RealSenseSource

    check_range("fps", args.fps, 0, low_open=True)
    _, channels, lcm = _hardware(args, None)
    channel = channels.camera(args.camera)
    source = RealSenseSource(args.width, args.height, args.fps, args.serial, args.playback)
    bridge = RealSenseBridge(lcm, source, channel, args.width, args.height)
    print(f"realsense bridge: {args.width}x{args.height} at {args.fps} fps on {channel}", flush=True)
    start = time.monotonic()
    try:
        while (args.duration is None or time.monotonic() - start < args.duration) and bridge.tick():
            pass
    except KeyboardInterrupt:
        pass
    finally:
        source.close()
    print(f"sent {bridge.frames_sent} frames")
    return 0


def main(argv: list[str] | None = None) -> int:
    """The driver command alone (see the module docstring); errors as the graspdiagram CLI prints them."""
    parser = argparse.ArgumentParser(prog="python -m graspdiagram.commands.driver",
                                     description="the driver bridges, without the other commands' dependencies")
    register(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"), None)
    args = parser.parse_args(["driver", *(sys.argv[1:] if argv is None else argv)])
    return run_command(lambda: args.func(args))


if __name__ == "__main__":
    sys.exit(main())
