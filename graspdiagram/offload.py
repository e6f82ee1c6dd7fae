"""Heavy work off the thread that commands the arm: the one mechanism of every system that
perceives, recognises, plans or writes the store (speech, segmentation, matching, hand tracking,
registration, grasp planning, training).

    inputs ─► OffloadedSystem.request() ─WorkRequest─► Worker (a thread) ─► WorkResult ─► `result` port
              (sequence, the inputs' time, the inputs)                     (the request's sequence
                                                                            and times, a status, the value)

The system's periodic update only hands requests to the worker and takes finished results in:
it never runs the work itself, so the diagram keeps stepping (and the station keeps commanding
the arm) while the work runs. When a result becomes visible is the Timing:

    MODELLED  a simulation run as fast as it goes: a result becomes visible at the request's
              time plus the system's latency (OffloadConfig.latency_s). Where the thread has not
              finished by then the update waits for it (simulated time stands still meanwhile),
              so a run reproduces from its seed whatever the machine's speed.
    REALTIME  hardware, or a rehearsal paced to the wall clock: a result is visible at the first
              update after the thread finished; the update never waits.

A request's inputs and a result's value are immutable values (numpy arrays frozen, see
`frozen`): they are referenced from the diagram's state, never copied with it (pydrake deep-
copies Python state at every update). The futures of requests in flight live in the system,
outside the state; a context restored from a clone resubmits a request whose future it lacks.
"""

from __future__ import annotations

import enum
import logging
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from graspdiagram.errors import GraspDiagramError

LOG = logging.getLogger("graspdiagram.offload")


class Timing(enum.Enum):
    MODELLED = "modelled"  # visible at the request's time + latency (simulation)
    REALTIME = "realtime"  # visible when ready (hardware, paced rehearsals)


@dataclass(frozen=True)
class OffloadConfig:
    timing: Timing = Timing.MODELLED
    latency_s: float = 0.0  # MODELLED: how long after its request a result becomes visible


class WorkStatus(enum.Enum):
    IDLE = "idle"  # nothing done yet
    DONE = "done"
    FAILED = "failed"  # the work raised: `reason` says why


@dataclass(frozen=True)
class WorkRequest:
    sequence: int  # a new request has a new sequence
    time: float  # the inputs' time: a frame's, an utterance's end, a request's
    inputs: Any = None
    key: Any = None  # what it asks for, where that is not its sequence (the system asks again when it changes)

    def __deepcopy__(self, memo):
        return self  # immutable: referenced, not copied, with the diagram's state


@dataclass(frozen=True)
class WorkResult:
    status: WorkStatus = WorkStatus.IDLE
    sequence: int = -1  # the request's
    request_time: float = 0.0  # the request's inputs' time
    visible_at: float = 0.0  # simulated time the result came out
    value: Any = None
    reason: str = ""  # FAILED: why
    compute_s: float = 0.0  # wall seconds the work took on its thread
    busy: bool = False  # a newer request is in flight (this is still the last result out)

    @property
    def done(self) -> bool:
        return self.status is WorkStatus.DONE

    def __deepcopy__(self, memo):
        return self


def frozen(array) -> np.ndarray:
    """An array no one may change: safe to share between the state, the worker and the outputs."""
    out = np.array(array, copy=True)
    out.setflags(write=False)
    return out


class Worker:
    """One thread doing one system's work, one request at a time, in order."""

    def __init__(self, work, name: str):
        self._work, self._name = work, name
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"offload-{name}")
        self._futures: dict[int, Future] = {}
        self._lock = threading.Lock()

    def _timed(self, request: WorkRequest):
        start = time.perf_counter()
        try:
            return self._work(request), None, time.perf_counter() - start
        except GraspDiagramError as err:  # a failure with a reason, reported on the port
            return None, err.problem + (f"; {err.fix}" if err.fix else ""), time.perf_counter() - start
        except Exception as err:  # noqa: BLE001 - a bug: reported, and logged with its trace
            LOG.exception("%s: the work raised", self._name)
            return None, f"{type(err).__name__}: {err}", time.perf_counter() - start

    def submit(self, request: WorkRequest) -> None:
        with self._lock:
            if request.sequence not in self._futures:
                self._futures[request.sequence] = self._pool.submit(self._timed, request)

    def ready(self, request: WorkRequest) -> bool:
        with self._lock:
            future = self._futures.get(request.sequence)
        return future is not None and future.done()

    def take(self, request: WorkRequest, t: float) -> WorkResult:
        """The request's result (waits for it), and forgets its future."""
        self.submit(request)  # a context restored from a clone may hold a request never submitted here
        with self._lock:
            future = self._futures[request.sequence]
        value, reason, compute_s = future.result()
        with self._lock:
            self._futures.pop(request.sequence, None)
        status = WorkStatus.FAILED if reason is not None else WorkStatus.DONE
        return WorkResult(status, request.sequence, request.time, t, value, reason or "", compute_s)


@dataclass(frozen=True)
class _OffloadState:
    pending: WorkRequest | None = None  # in flight
    result: WorkResult = field(default_factory=WorkResult)  # the last one out
    requested: int = -1  # the last request's sequence ...
    requested_key: Any = None  # ... and key

    def __deepcopy__(self, memo):
        return self  # replaced, never mutated


class OffloadedSystem(LeafSystem):
    """A LeafSystem whose work runs on a Worker (see the module docstring).

    A subclass declares its input ports, then implements
      request(context, state) -> WorkRequest | None   what to ask now (None: nothing new);
                                                      `state.requested`, `state.requested_key`: the
                                                      last request's sequence and key
      work(request) -> value                          on the worker thread (request.inputs, its
                                                      sequence and time); raise GraspDiagramError
                                                      to fail with a reason
    and reads `self.result(context)` in its own output ports. Output `result` (WorkResult): the
    last result, `busy` while a newer request is in flight."""

    def __init__(self, name: str, period_s: float, config: OffloadConfig = OffloadConfig()):
        super().__init__()
        self.offload = config
        self._worker = Worker(self.work, name)
        self._offload_state = self.DeclareAbstractState(AbstractValue.Make(_OffloadState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._offload_update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._offload_update)  # ExecuteForcedEvents: tests, scripts
        self.DeclareAbstractOutputPort("result", lambda: AbstractValue.Make(WorkResult()),
                                       lambda context, value: value.set_value(self.result(context)),
                                       {self.abstract_state_ticket(self._offload_state)})

    # -- for subclasses -----------------------------------------------------------------------
    def request(self, context, state: _OffloadState) -> WorkRequest | None:
        raise NotImplementedError

    def work(self, request: WorkRequest):
        raise NotImplementedError

    def result(self, context) -> WorkResult:
        s = self.offload_state(context)
        return replace(s.result, busy=True) if s.pending is not None else s.result

    def offload_state(self, context) -> _OffloadState:
        return context.get_abstract_state(self._offload_state).get_value()

    # -- the update ---------------------------------------------------------------------------
    def _offload_update(self, context, drake_state) -> None:
        t = context.get_time()
        s = self.offload_state(context)
        if s.pending is not None and self._due(s.pending, t):
            s = replace(s, pending=None, result=self._worker.take(s.pending, t))
        if s.pending is None:
            request = self.request(context, s)
            if request is not None:
                self._worker.submit(request)
                s = replace(s, pending=request, requested=request.sequence, requested_key=request.key)
                if self._due(request, t):  # no latency modelled: visible at once
                    s = replace(s, pending=None, result=self._worker.take(request, t))
        drake_state.get_mutable_abstract_state(self._offload_state).set_value(s)

    def _due(self, request: WorkRequest, t: float) -> bool:
        if self.offload.timing is Timing.REALTIME:
            return self._worker.ready(request)
        return t + 1e-9 >= request.time + self.offload.latency_s


class RequestedWork(OffloadedSystem):
    """Work asked for on an input port: input `request` (WorkRequest, or None for nothing yet),
    taken once per new sequence; `work_function(inputs)` runs on the worker thread; output
    `result`. The task supervisor asks a Registrar and a grasp planner this way."""

    def __init__(self, name: str, work_function, period_s: float, config: OffloadConfig = OffloadConfig()):
        super().__init__(name, period_s, config)
        self._function = work_function
        self._request = self.DeclareAbstractInputPort("request", AbstractValue.Make(None))

    def request(self, context, state) -> WorkRequest | None:
        asked = self._request.Eval(context) if self._request.HasValue(context) else None
        if asked is None or asked.sequence == state.requested:
            return None
        return asked

    def work(self, request: WorkRequest):
        return self._function(request.inputs)
