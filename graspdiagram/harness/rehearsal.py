"""Rehearsals of the single-demo diagram on hardware. In one process: the hardware diagram
(make_station(hardware=True)) and graspdiagram hwsim share an in-process LCM bus (memq), so the
diagram drives the simulated arm through the messages, stamps, expiry and freshness checks it
would use with a real arm, while the runner moves the object in hwsim's world and judges the
attempts on hwsim's station (the hardware diagram never sees it). Both run on the simulation
clock (station/hardware/clock.py), so the real limits hold however slowly the one process runs.
In two processes: the same hardware diagram on the scenario's real bus, hwsim in its own
process, on the wall clock at the scenario's hardware.time_scale, the object moved and judged
over hwsim's world channel (hwsim/world.py)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import Diagram, DiagramBuilder

from graspdiagram.hwsim.peer import HwSim
from graspdiagram.hwsim.process import rehearsal_scenario
from graspdiagram.hwsim.world import RemoteWorld
from graspdiagram.scenario import Scenario
from graspdiagram.single_demo.diagram import SingleDemoDiagram, build_single_demo_diagram
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.harness.single_demo_runner import RunnerConfig, SingleDemoRunner
from graspdiagram.harness.world import HwsimProcessWorld, SimulatedWorld, World
from graspdiagram.single_demo.trainer import Trainer
from graspdiagram.station.hardware.bus import make_lcm
from graspdiagram.station.hardware.clock import SIMULATION


@dataclass
class Rehearsal:
    """The hardware single-demo diagram (`built`), the world its object lies in, and the
    diagram a runner simulates (the hardware diagram alone, or with hwsim beside it)."""

    built: SingleDemoDiagram
    world: World
    diagram: Diagram

    def runner(self, scenario: Scenario, config: RunnerConfig = RunnerConfig(), watched: bool = False
               ) -> SingleDemoRunner:
        return SingleDemoRunner(self.built, scenario, config, watched=watched, world=self.world, diagram=self.diagram)


def one_process_scenario(scenario: Scenario) -> Scenario:
    """The scenario on the simulation clock: stamps and freshness in simulated seconds, shared
    by hwsim and the hardware diagram in one simulator (time_scale means nothing there)."""
    return dataclasses.replace(scenario, hardware=dataclasses.replace(scenario.hardware, clock=SIMULATION,
                                                                      time_scale=1.0))


def build_rehearsal(scenario: Scenario, instance: str, trainer: Trainer | None = None,
                    config: SingleDemoConfig = SingleDemoConfig()) -> Rehearsal:
    """The hardware single-demo diagram and hwsim (the scenario's arm, objects and cameras) on
    one memq bus, in one outer diagram, both on the simulation clock at the scenario's real
    freshness limits."""
    scenario = one_process_scenario(scenario)
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    hwsim = builder.AddNamedSystem("hwsim", HwSim(scenario, lcm=lcm))
    built = build_single_demo_diagram(scenario, trainer, config, hardware=True, lcm=lcm)
    builder.AddNamedSystem("single_demo", built.diagram)
    diagram = builder.Build()
    diagram.set_name(f"rehearsal_{scenario.arm}")
    return Rehearsal(built, SimulatedWorld(hwsim.station), diagram)


def build_process_rehearsal(scenario: Scenario, instance: str, trainer: Trainer | None = None,
                            config: SingleDemoConfig = SingleDemoConfig(),
                            meshcat=None) -> Rehearsal:
    """The hardware single-demo diagram on the scenario's bus (its hardware.lcm_url) for hwsim in
    ANOTHER process (hwsim/process.py, or one the user started with the same scenario): the
    world is reached over hwsim's world channel. The real freshness limits, unless the scenario
    relaxes them (hardware.rehearsal_age_floor, see rehearsal_scenario)."""
    scenario = rehearsal_scenario(scenario)
    lcm = make_lcm(scenario.hardware)
    built = build_single_demo_diagram(scenario, trainer, config, meshcat=meshcat, hardware=True, lcm=lcm)
    return Rehearsal(built, HwsimProcessWorld(RemoteWorld(lcm), [instance]), built.diagram)
