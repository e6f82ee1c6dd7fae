"""Faults a rehearsal can switch on in hwsim while it runs: silent or late status, a driver
reporting another control mode or a stopped robot."""

from __future__ import annotations

from dataclasses import dataclass, replace

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem


@dataclass(frozen=True)
class Injection:
    status_stopped: bool = False  # the arm's driver publishes no status (a killed bridge)
    status_delay: float = 0.0  # s: status stamps lag the clock (a late stream)
    control_mode: int | None = None  # reported control mode (None: the one it runs)
    robot_mode: int | None = None  # reported lcmt_panda_status robot mode (None: moving)


class FaultInjection(LeafSystem):
    """Holds the Injection in state. Input driver_running (the arm driver still runs; default
    true). Outputs status_active (publish status?), status_delay (s) and the injection itself."""

    def __init__(self):
        super().__init__()
        self._state = self.DeclareAbstractState(AbstractValue.Make(Injection()))
        self._running = self.DeclareAbstractInputPort("driver_running", AbstractValue.Make(True))
        tickets = {self.all_state_ticket()}
        self.DeclareAbstractOutputPort("status_active", lambda: AbstractValue.Make(True), self._calc_active)
        self.DeclareVectorOutputPort("status_delay", 1,
                                     lambda c, o: o.SetFromVector([self.injection(c).status_delay]),
                                     prerequisites_of_calc=tickets)
        self.DeclareAbstractOutputPort("injection", lambda: AbstractValue.Make(Injection()),
                                       lambda c, o: o.set_value(self.injection(c)), prerequisites_of_calc=tickets)

    def _calc_active(self, context, output):
        running = self._running.Eval(context) if self._running.HasValue(context) else True
        output.set_value(bool(running) and not self.injection(context).status_stopped)

    def injection(self, context) -> Injection:
        return context.get_abstract_state(int(self._state)).get_value()

    def inject(self, context, **changes) -> None:
        """Switches faults on or off in this system's context (e.g. status_stopped=True)."""
        value = replace(self.injection(context), **changes)
        context.get_mutable_abstract_state(int(self._state)).set_value(value)
