"""The hardware station and hwsim in one process over memq:// (one Simulator), for tests."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.hwsim.peer import HwSim
from graspdiagram.scenario import Scenario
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
    def __init__(self, scenario: Scenario, realtime: float = 0.0):
        self.lcm = DrakeLcm("memq://")
        builder = DiagramBuilder()
        self.station = builder.AddSystem(HardwareStation(scenario, lcm=self.lcm))
        self.hwsim = builder.AddSystem(HwSim(scenario, lcm=self.lcm))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.simulator.set_target_realtime_rate(realtime)
        self.root = self.simulator.get_mutable_context()
        self.context = self.station.GetMyMutableContextFromRoot(self.root)

    def tap(self, channel: str, lcm_type) -> Tap:
        tap = Tap(lcm_type, self.root.get_time)
        self.lcm.Subscribe(channel, tap)
        return tap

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
