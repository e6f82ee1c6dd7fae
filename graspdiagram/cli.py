"""The `graspdiagram` command: one sub-command per job, each defined beside the code it runs.

Each module in COMMAND_MODULES exposes `register(sub, bench_sub)`, which adds its sub-commands
(and its `bench WHAT` entries) and sets `func` on each. The options they share (`--json PATH`,
`-` for stdout; `--store PATH`; `--arm`; a bench's `--set`) and the checks on values come from
graspdiagram.commands.options. User errors (GraspDiagramError) print the problem and the fix
and exit 2.
"""

from __future__ import annotations

import argparse
import faulthandler
import importlib
import sys

from graspdiagram.errors import run_command

COMMAND_MODULES = [
    "graspdiagram.commands.station",  # sim, bench station
    "graspdiagram.commands.single_demo",  # demo, bench single-demo
    "graspdiagram.commands.voice",  # hear, bench voice
    "graspdiagram.commands.objects",  # objects list|show|forget|rename|export|import
    "graspdiagram.commands.cpcvv",  # data synth|render, train cpcvv, bench cpcvv
    "graspdiagram.commands.registration",  # hands, segment, learn, bench registration
    "graspdiagram.commands.imitation",  # bench imitation
    "graspdiagram.commands.diagrams",  # diagrams (DOT/SVG drawn from the code)
    "graspdiagram.commands.hwsim",  # hwsim (the hardware-simulating peer)
    "graspdiagram.commands.driver",  # driver panda|gen3|realsense (bridges on the robot computer)
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="graspdiagram",
        description="Teach a robot arm to grasp an object from one demonstration (Drake).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    bench = sub.add_parser("bench", help="benchmarks (JSON out)")
    bench_sub = bench.add_subparsers(dest="bench", required=True, metavar="WHAT")
    for name in COMMAND_MODULES:
        module = importlib.import_module(name)
        module.register(sub, bench_sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    # A crash in native code (Drake, VTK, torch) prints every thread's Python stack: the worker
    # threads of graspdiagram/offload.py run beside the simulator. (pytest enables its own.)
    if not faulthandler.is_enabled() and sys.__stderr__ is not None:
        faulthandler.enable(file=sys.__stderr__)
    args = build_parser().parse_args(argv)
    return run_command(lambda: args.func(args))


if __name__ == "__main__":
    sys.exit(main())
