"""The offload mechanism (graspdiagram/offload.py) with fixed inputs: results matched to their
requests by sequence, visible at the modelled simulated time and not before, failures reported
with their reason, and (timing REALTIME) a diagram that keeps stepping while the work runs."""

import threading

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from graspdiagram.errors import GraspDiagramError
from graspdiagram.offload import OffloadConfig, OffloadedSystem, Timing, WorkRequest, WorkStatus, frozen


class Doubler(OffloadedSystem):
    """Asks for twice its input (a (sequence, value) pair) whenever the sequence is new."""

    def __init__(self, config: OffloadConfig, work=None):
        self.calls = []
        self._custom = work
        super().__init__("doubler", 0.05, config)
        self._x = self.DeclareAbstractInputPort("x", AbstractValue.Make((-1, 0.0)))

    def request(self, context, state):
        sequence, value = self._x.Eval(context)
        if sequence < 0 or sequence == state.requested:
            return None
        return WorkRequest(sequence, context.get_time(), value)

    def work(self, request):
        value = request.inputs
        self.calls.append(value)
        if self._custom is not None:
            return self._custom(value)
        if value < 0:
            raise GraspDiagramError("negative input", "give a positive one")
        return 2 * value


def _rig(config, work=None):
    system = Doubler(config, work)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    system.GetInputPort("x").FixValue(context, AbstractValue.Make((-1, 0.0)))
    simulator.Initialize()
    return system, simulator, context


def test_a_result_is_visible_at_its_request_time_plus_the_latency_and_not_before():
    system, simulator, context = _rig(OffloadConfig(Timing.MODELLED, latency_s=0.3))
    out = system.GetOutputPort("result")
    assert out.Eval(context).status is WorkStatus.IDLE
    simulator.AdvanceTo(0.1)
    system.GetInputPort("x").FixValue(context, AbstractValue.Make((7, 1.5)))
    simulator.AdvanceTo(0.35)  # asked at the update at 0.1 (Drake handles an AdvanceTo's end events next): busy until 0.4
    busy = out.Eval(context)
    assert busy.busy and busy.status is WorkStatus.IDLE and busy.value is None
    simulator.AdvanceTo(0.5)
    done = out.Eval(context)
    assert done.status is WorkStatus.DONE and not done.busy and done.value == 3.0 and done.sequence == 7
    assert done.request_time == pytest.approx(0.1) and done.visible_at == pytest.approx(0.4)
    assert done.compute_s >= 0.0 and system.calls == [1.5]
    simulator.AdvanceTo(1.0)  # the same request is not worked again
    assert system.calls == [1.5]


def test_a_failure_is_reported_with_its_reason_and_the_next_request_still_runs():
    system, simulator, context = _rig(OffloadConfig())
    out = system.GetOutputPort("result")
    system.GetInputPort("x").FixValue(context, AbstractValue.Make((1, -1.0)))
    simulator.AdvanceTo(0.1)
    failed = out.Eval(context)
    assert failed.status is WorkStatus.FAILED and failed.sequence == 1
    assert "negative input" in failed.reason and "give a positive one" in failed.reason
    system.GetInputPort("x").FixValue(context, AbstractValue.Make((2, 4.0)))
    simulator.AdvanceTo(0.2)
    assert (out.Eval(context).status, out.Eval(context).value) == (WorkStatus.DONE, 8.0)


def test_a_newer_request_waits_for_the_one_in_flight_and_each_result_names_its_request():
    # the consumer tells a stale result (an older sequence) from the one it waits for
    system, simulator, context = _rig(OffloadConfig(latency_s=0.2))
    out = system.GetOutputPort("result")
    system.GetInputPort("x").FixValue(context, AbstractValue.Make((1, 1.0)))
    simulator.AdvanceTo(0.1)
    system.GetInputPort("x").FixValue(context, AbstractValue.Make((2, 5.0)))  # while 1 is in flight
    simulator.AdvanceTo(0.25)
    stale = out.Eval(context)
    assert stale.sequence == 1 and stale.value == 2.0 and stale.done and stale.busy  # 2 now in flight
    simulator.AdvanceTo(0.5)
    fresh = out.Eval(context)
    assert (fresh.sequence, fresh.value, fresh.status, fresh.busy) == (2, 10.0, WorkStatus.DONE, False)
    assert system.calls == [1.0, 5.0]


def test_modelled_timing_waits_for_a_slow_worker_so_runs_repeat_whatever_the_machine():
    release = threading.Event()

    def slow(value):
        release.wait(timeout=30)
        return value + 1

    system, simulator, context = _rig(OffloadConfig(latency_s=0.1), slow)
    system.GetInputPort("x").FixValue(context, AbstractValue.Make((1, 1.0)))
    threading.Timer(0.3, release.set).start()  # the work ends on the wall clock, after its latency
    simulator.AdvanceTo(0.3)
    result = system.GetOutputPort("result").Eval(context)
    assert result.done and result.value == 2.0 and result.visible_at == pytest.approx(0.1)  # asked at 0


class Ticker(LeafSystem):
    """Stands in for the control loop: counts its periodic publishes."""

    def __init__(self):
        super().__init__()
        self.ticks = 0
        self.DeclarePeriodicPublishEvent(0.01, 0.0, self._tick)

    def _tick(self, context):
        self.ticks += 1


def test_with_realtime_timing_the_diagram_keeps_stepping_while_the_work_runs():
    # the work finishes only once the diagram has simulated a second with it in flight: an
    # update that waited for the work would never get there (the wait below would time out)
    stepped = threading.Event()

    def blocks_until_the_diagram_stepped(value):
        assert stepped.wait(timeout=60), "the diagram did not step while the work was in flight"
        return value

    builder = DiagramBuilder()
    worker = builder.AddSystem(Doubler(OffloadConfig(Timing.REALTIME), blocks_until_the_diagram_stepped))
    ticker = builder.AddSystem(Ticker())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    worker_context = worker.GetMyContextFromRoot(context)
    worker.GetInputPort("x").FixValue(worker_context, AbstractValue.Make((1, 3.0)))
    simulator.AdvanceTo(1.0)
    assert worker.GetOutputPort("result").Eval(worker_context).busy
    assert ticker.ticks >= 100  # the control loop ran at its rate meanwhile
    stepped.set()
    for _ in range(200):
        simulator.AdvanceTo(context.get_time() + 0.05)
        if worker.GetOutputPort("result").Eval(worker_context).done:
            break
    assert worker.GetOutputPort("result").Eval(worker_context).value == 3.0


def test_frozen_values_are_shared_not_copied_with_the_state():
    image = frozen(np.zeros((480, 640, 3), np.uint8))
    assert not image.flags.writeable
    request = WorkRequest(1, 0.0, image)
    value = AbstractValue.Make(request)
    assert value.Clone().get_value() is request  # a clone of the state references the same request
