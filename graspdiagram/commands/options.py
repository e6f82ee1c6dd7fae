"""The options every command spells the same way, and the checks on their values.

- `--json PATH` writes the command's JSON report to PATH (through graspdiagram.atomic); `-`
  prints it on stdout instead, and the command's summary lines then go to stderr so that stdout
  holds one JSON document.
- `--store PATH` is the object store file; left out, the store is paths.default_store_path().
- `--arm` takes the names of the arm registry (graspdiagram.station.arms.ARMS); `--set` a
  bench's set names (graspdiagram.bench.sets).
- `--ray [ADDRESS]` and `--workers N` (add_scaleout_options, scaleout_from): the command's jobs
  as Ray tasks, on a local Ray (no ADDRESS) or a running cluster; without `--ray` everything
  runs in-process and Ray is never imported. Finished rows are kept beside the JSON report
  (`<report>.partial/`) until it is written, so rerunning an interrupted command resumes it.
- `check_range` and `parse_point` turn a bad value into a GraspDiagramError with a fix, so a
  handler refuses it before any work starts.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from graspdiagram.atomic import json_text, write_json
from graspdiagram.bench.sets import BenchSet
from graspdiagram.errors import GraspDiagramError
from graspdiagram.scaleout import LOCAL, ScaleOut
from graspdiagram.station.arms import ARMS

JSON_STDOUT = "-"
STORE_HELP = "object store file (default: $GRASPDIAGRAM_STORE, else objects.db in the user's data folder)"


def add_json_option(parser: argparse.ArgumentParser, what: str, required: bool = False) -> None:
    parser.add_argument("--json", type=Path, metavar="PATH", required=required,
                        help=f"write {what} as JSON to PATH ('-': print it on stdout)")


def add_store_option(parser: argparse.ArgumentParser, help: str = STORE_HELP) -> None:
    parser.add_argument("--store", type=Path, metavar="PATH", default=None, help=help)


def add_scenario_option(parser: argparse.ArgumentParser, default: str = "the default scenario") -> None:
    """`--scenario FILE`: the scenario YAML whose arm, table and Drake configs (plant, cameras,
    simulator, visualization) the command runs with; the command places its own objects."""
    parser.add_argument("--scenario", type=Path, metavar="FILE", default=None,
                        help=f"scenario YAML, e.g. diagrams/panda_tabletop.yaml (default: {default})")


def arm_names() -> list[str]:
    return list(ARMS)


def add_arm_option(parser: argparse.ArgumentParser, default: str | None = None, required: bool = False,
                   several: bool = False) -> None:
    """`--arm NAME` (or, with several, `--arm NAME [NAME ...]` into args.arms, default every arm)."""
    if several:
        parser.add_argument("--arm", dest="arms", nargs="+", choices=arm_names(), default=arm_names(),
                            metavar="ARM", help=f"arms to run ({', '.join(arm_names())}; default all)")
    else:
        parser.add_argument("--arm", choices=arm_names(), default=default, required=required,
                            help=f"arm ({', '.join(arm_names())})"
                                 + (f"; default {default}" if default else ""))


def add_set_option(parser: argparse.ArgumentParser, sets: dict[str, BenchSet], default: str = "dev") -> None:
    """`--set NAME` of a bench, its help listing each set's role and data (docs/evaluation.md)."""
    listed = "; ".join(f"{name}: {s.role}, {s.what}" for name, s in sets.items())
    parser.add_argument("--set", choices=list(sets), default=default,
                        help=f"which data (docs/evaluation.md; default {default}): {listed}".replace("%", "%%"))


@dataclass(frozen=True)
class Output:
    """Where one command's report goes: summary lines, and its JSON (`--json PATH`, `-`: stdout)."""

    json_path: Path | None

    @property
    def json_on_stdout(self) -> bool:
        return self.json_path is not None and str(self.json_path) == JSON_STDOUT

    def say(self, line: str = "") -> None:
        """A summary line: stdout, or stderr while stdout carries the JSON."""
        print(line, file=sys.stderr if self.json_on_stdout else sys.stdout, flush=True)

    def write(self, payload, indent: int = 1) -> None:
        """The JSON report, if one was asked for; a file is named in a summary line."""
        if self.json_path is None:
            return
        if self.json_on_stdout:
            sys.stdout.write(json_text(payload, indent))
            sys.stdout.flush()
            return
        write_json(self.json_path, payload, indent)
        self.say(f"wrote {self.json_path}")

    def beside(self, suffix: str) -> Path | None:
        """A file beside the JSON report (a plot), or None when the JSON goes to stdout or nowhere."""
        if self.json_path is None or self.json_on_stdout:
            return None
        return self.json_path.with_suffix(suffix)


def check_range(option: str, value, low=None, high=None, *, low_open: bool = False,
                high_open: bool = False) -> None:
    """Refuses `value` of `--option` outside [low, high] (an open end excludes the bound)."""
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and (value >= high if high_open else value > high)
    if not (too_low or too_high):
        return
    if low is not None and high is not None:
        ends = ("excluded" if low_open else "included", "excluded" if high_open else "included")
        need = f"between {low} ({ends[0]}) and {high} ({ends[1]})"
    elif low is not None:
        need = f"above {low}" if low_open else f"{low} or more"
    else:
        need = f"below {high}" if high_open else f"{high} or less"
    raise GraspDiagramError(f"--{option} {value} is out of range", f"pass --{option} {need}")


def parse_point(text: str) -> tuple[float, float]:
    """A pixel prompt `X,Y`."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise GraspDiagramError(f"cannot read the point {text!r}",
                                "give --point X,Y in pixels, e.g. --point 320,240") from None
    if x < 0 or y < 0:
        raise GraspDiagramError(f"the point {text!r} lies outside the image",
                                "give --point X,Y with both pixel coordinates 0 or more")
    return x, y


SCALEOUT_OPTIONS = ("ray", "workers")


def add_scaleout_options(parser: argparse.ArgumentParser, what: str = "job", note: str = "") -> None:
    """`--ray [ADDRESS]` and `--workers N`: each `what` one Ray task; `note` adds what a cluster
    must share (paths)."""
    parser.add_argument("--ray", nargs="?", const=LOCAL, default=None, metavar="ADDRESS",
                        help=f"run each {what} as a Ray task: alone, on a Ray started here; with ADDRESS "
                             "(e.g. HEAD:6379, or auto), on that running cluster (needs the ray extra)"
                             + (f"; {note}" if note else ""))
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="with --ray: at most N tasks at once (default: the local cores, or the cluster's CPUs)")


def scaleout_from(args: argparse.Namespace, out: Output | None = None, ignore: tuple[str, ...] = ()) -> ScaleOut:
    """The ScaleOut of a command's `--ray`/`--workers`; with `out` (a JSON file) finished rows
    are kept beside it, tied to the command's other options (all but `ignore`, which cannot
    change a row)."""
    if args.workers is not None:
        if args.ray is None:
            raise GraspDiagramError("--workers needs --ray", f"add --ray, e.g. --ray --workers {args.workers}")
        check_range("workers", args.workers, 1)
    partial = out.beside(".partial") if out is not None else None
    skip = {"func", "json", *SCALEOUT_OPTIONS, *ignore}
    identity = {k: (str(v) if isinstance(v, Path) else v) for k, v in sorted(vars(args).items())
                if k not in skip}
    return ScaleOut(ray=args.ray, workers=args.workers, partial=partial, identity=identity)
