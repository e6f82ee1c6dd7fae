"""Work in a spawned child process, for training that must not run inside the process that
steps the simulator and commands the arm: its Python then never holds that process's
interpreter lock, and torch's training threads never run beside the simulator's (training on
a thread of that process crashed it in CI, 2026-12-20).

    value = run_in_child(target, args, on_progress)    # blocks the calling (worker) thread

`target(send, *args)` runs in a fresh interpreter (spawn: no simulator, no threads inherited) and
reports through `send`: ("progress", *values) any number of times, then ("done", value). What it
raises comes back: a GraspDiagramError as itself, anything else as a RuntimeError with the
child's trace; a child that dies without a result is a GraspDiagramError naming its exit code.
Arguments and values cross as pickles that only this process and its own child write: plain
values and numpy arrays (torch tensors as arrays, with no shared-memory handles).
"""

from __future__ import annotations

import multiprocessing
import traceback
from typing import Any, Callable

from graspdiagram.errors import GraspDiagramError


def run_in_child(target: Callable, args: tuple, on_progress: Callable | None = None,
                 name: str = "graspdiagram-child") -> Any:
    context = multiprocessing.get_context("spawn")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child_main, name=name, daemon=True, args=(send, target, args))
    child.start()
    send.close()  # the child holds the only sending end: its death ends the pipe
    try:
        while True:
            try:
                kind, *payload = receive.recv()
            except EOFError:
                child.join(timeout=5.0)
                raise GraspDiagramError(
                    f"{name}: the process ended without a result (exit code {child.exitcode})",
                    "see its output above; a negative code is the signal that ended it (-9: killed, "
                    "e.g. for memory)") from None
            if kind == "progress":
                if on_progress is not None:
                    on_progress(*payload)
            elif kind == "failed":
                raise GraspDiagramError(*payload)
            elif kind == "error":
                raise RuntimeError(f"{name}: the process raised: {payload[0]}")
            else:
                return payload[0]
    finally:
        receive.close()
        child.join(timeout=5.0)
        if child.is_alive():
            child.kill()


def _child_main(send, target: Callable, args: tuple) -> None:
    try:
        target(send, *args)
    except GraspDiagramError as err:
        send.send(("failed", err.problem, err.fix))
    except Exception:  # noqa: BLE001 - a bug: its trace goes to the parent
        send.send(("error", traceback.format_exc()))
    finally:
        send.close()
