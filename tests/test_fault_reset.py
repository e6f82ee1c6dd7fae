"""FaultReset with a fake latching station: reset pressed as rising edges until the fault clears;
a fault that never clears and a world never ready end in clear errors."""

import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from graspdiagram.errors import GraspDiagramError
from graspdiagram.station import ports
from graspdiagram.station.fault_reset import FaultReset


class LatchingStation(LeafSystem):
    """Faulted until `clears_after` s; then a rising edge of fault_reset clears it."""

    def __init__(self, clears_after: float):
        super().__init__()
        self.clears_after = clears_after
        self._reset = self.DeclareVectorInputPort(ports.FAULT_RESET, 1)
        self._state = self.DeclareAbstractState(AbstractValue.Make(("waiting: no status", 0.0)))
        self.edges = 0
        self.DeclarePeriodicUnrestrictedUpdateEvent(0.05, 0.0, self._update)
        self.DeclareAbstractOutputPort(ports.FAULT, lambda: AbstractValue.Make(""),
                                       lambda c, v: v.set_value(c.get_abstract_state(0).get_value()[0]),
                                       {self.all_state_ticket()})

    def _update(self, context, state):
        fault, last = context.get_abstract_state(0).get_value()
        now = float(self._reset.Eval(context)[0])
        if now > 0.5 >= last:
            self.edges += 1
            if context.get_time() >= self.clears_after:
                fault = ""
        state.get_mutable_abstract_state(0).set_value((fault, now))


def _rig(clears_after: float):
    builder = DiagramBuilder()
    station = builder.AddSystem(LatchingStation(clears_after))
    builder.ExportInput(station.GetInputPort(ports.FAULT_RESET), ports.FAULT_RESET)
    builder.ExportOutput(station.GetOutputPort(ports.FAULT), ports.FAULT)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    resets = FaultReset(diagram, context)
    simulator.Initialize()
    advance = lambda: simulator.AdvanceTo(context.get_time() + 0.1)  # noqa: E731
    return station, resets, advance, context


def test_reset_is_pressed_until_the_fault_clears_then_released():
    station, resets, advance, context = _rig(clears_after=0.5)
    assert resets.fault.startswith("waiting")
    resets.until_clear(advance, context.get_time)
    assert resets.fault == "" and station.edges >= 2  # pressed more than once: rising edges
    assert context.get_time() >= 0.5


def test_a_fault_that_never_clears_is_an_error_naming_it():
    _, resets, advance, context = _rig(clears_after=1e9)
    with pytest.raises(GraspDiagramError, match="the robot reports a fault: waiting: no status"):
        resets.until_clear(advance, context.get_time, timeout_s=1.0)


def test_a_world_never_ready_is_the_callers_error():
    _, resets, advance, context = _rig(clears_after=0.0)
    with pytest.raises(GraspDiagramError, match="no object poses"):
        resets.until_clear(advance, context.get_time, timeout_s=0.5, ready=lambda: False,
                           not_ready=GraspDiagramError("the world reports no object poses"))
