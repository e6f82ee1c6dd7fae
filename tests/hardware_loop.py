"""The hardware station and hwsim in one process over memq:// (one Simulator), for tests.

Both run on the simulation clock by default (station/hardware/clock.py), as a one-process
rehearsal does: every stamp, age and expiry is in simulated seconds, so the scenario's real
limits (50 ms status, 0.1 s expiry) hold however slowly this machine runs the simulation.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.hwsim.peer import HwSim
from graspdiagram.scenario import Scenario
from graspdiagram.station.hardware.clock import SIMULATION, Clock, clock_for
from graspdiagram.station.hardware.station import HardwareStation


@dataclass
class Tap:
    """Every message seen on one channel: (wall time of arrival, decoded message); `sim_times`
    holds the simulation time at each arrival."""

    lcm_type: type
    sim_clock: object
    messages: list = field(default_factory=list)
    sim_times: list = field(default_factory=list)

    def __call__(self, data: bytes) -> None:
        self.messages.append((time.time(), self.lcm_type.decode(data)))
        self.sim_times.append(self.sim_clock())


class Loop:
    """`clock`: both sides' (default: the simulation clock; a test of the wall-clock stamps
    gives a WallClock)."""

    def __init__(self, scenario: Scenario, clock: Clock | None = None):
        if clock is None:
            scenario = dataclasses.replace(scenario, hardware=dataclasses.replace(scenario.hardware, clock=SIMULATION))
            clock = clock_for(scenario.hardware)
        self.clock = clock
        self.lcm = DrakeLcm("memq://")
        builder = DiagramBuilder()
        self.station = builder.AddSystem(HardwareStation(scenario, lcm=self.lcm, clock=clock))
        self.hwsim = builder.AddSystem(HwSim(scenario, lcm=self.lcm, clock=clock))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.simulator.set_target_realtime_rate(0.0)  # as fast as it goes: the clock is the simulation's
        self.root = self.simulator.get_mutable_context()
        self.context = self.station.GetMyMutableContextFromRoot(self.root)

    def tap(self, channel: str, lcm_type) -> Tap:
        tap = Tap(lcm_type, self.root.get_time)
        self.lcm.Subscribe(channel, tap)
        return tap

    def now(self) -> float:
        """The loop's clock now (seconds, as the stamps count them)."""
        return self.clock.now(self.root)

    def advance(self, t: float) -> None:
        self.simulator.AdvanceTo(t)

    def out(self, name: str):
        return self.station.GetOutputPort(name).Eval(self.context)

    def fix(self, name: str, value) -> None:
        self.station.GetInputPort(name).FixValue(self.context, value)

    def fault_time(self) -> float | None:
        """The simulation time at which the station's watchdog latched its fault."""
        monitor = self.station.monitor
        return monitor.monitor_state(monitor.GetMyContextFromRoot(self.root)).fault_time

    def sim_out(self, name: str):
        """An output of the simulated station inside hwsim (ground truth, for assertions)."""
        return self.hwsim.station.GetOutputPort(name).Eval(self.hwsim.station.GetMyContextFromRoot(self.root))
