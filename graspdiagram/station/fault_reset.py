"""Starting a method's diagram on a station that latches faults (the hardware station latches one
while its streams start): reset is pressed, a rising edge every other step as a person would
press it, until the fault clears and the world around the diagram is ready."""

from __future__ import annotations

from typing import Callable

from graspdiagram.errors import GraspDiagramError
from graspdiagram.station import ports


class FaultReset:
    """The station's `fault` output and `fault_reset` input, as a method's diagram exports them,
    on the diagram's context (a simulated station never faults: nothing to press)."""

    def __init__(self, diagram, context):
        self._fault = diagram.GetOutputPort(ports.FAULT)
        self._reset = diagram.GetInputPort(ports.FAULT_RESET)
        self._context = context
        self.press(False)

    @property
    def fault(self) -> str:
        return self._fault.Eval(self._context)

    def press(self, down: bool) -> None:
        self._reset.FixValue(self._context, [1.0 if down else 0.0])

    def until_clear(self, advance: Callable[[], None], now: Callable[[], float], timeout_s: float = 10.0,
                    ready: Callable[[], bool] = lambda: True, not_ready: GraspDiagramError | None = None,
                    not_before: float = 0.0) -> None:
        """Advances until no fault, `ready()` and the time `not_before` (the first step, for the
        streams to start flowing); raises after `timeout_s` (simulated) with the fault, or
        `not_ready` where the world was not ready."""
        end, pressed = now() + timeout_s, False
        while self.fault or now() < not_before - 1e-9 or not ready():
            if now() >= end:
                if self.fault or not_ready is None:
                    raise GraspDiagramError(f"the robot reports a fault: {self.fault or 'none, yet not ready'}",
                                            "check that the arm (or graspdiagram hwsim) publishes its status")
                raise not_ready
            pressed = not pressed and bool(self.fault)
            self.press(pressed)
            advance()
        self.press(False)
