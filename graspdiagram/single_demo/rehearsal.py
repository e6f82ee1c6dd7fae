"""A rehearsal of the single-demo diagram on hardware. In one process: the hardware diagram
(make_station(hardware=True)) and graspdiagram hwsim share an in-process LCM bus (memq), so the
diagram drives the simulated arm through the messages, wall-clock stamps, expiry and freshness
checks it would use with a real arm, while the runner moves the objects in hwsim's world and
the world's true poses judge the attempts (the hardware diagram never sees them otherwise).
In two processes: the same hardware diagram on the scenario's real bus, hwsim in its own process,
the objects moved and judged over hwsim's world channel (hwsim/world.py)."""

from __future__ import annotations

from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.hwsim.peer import TRUE_BODY_POSES as HWSIM_TRUE_BODY_POSES
from graspdiagram.hwsim.peer import HwSim
from graspdiagram.hwsim.process import rehearsal_scenario
from graspdiagram.hwsim.world import RemoteWorld
from graspdiagram.scenario import Scenario
from graspdiagram.single_demo.diagram import TRUE_BODY_POSES, SingleDemoDiagram, build_single_demo_diagram
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.single_demo.runner import HwsimProcessWorld, SimulatedWorld
from graspdiagram.single_demo.trainer import BackgroundTrainer
from graspdiagram.station.hardware.bus import make_lcm


def build_rehearsal(scenario: Scenario, instance: str, trainer: BackgroundTrainer | None = None,
                    config: SingleDemoConfig = SingleDemoConfig()) -> tuple[SingleDemoDiagram, SimulatedWorld]:
    """The hardware single-demo diagram and hwsim (the scenario's arm, objects and cameras) on
    one memq bus, in one outer diagram: (the single-demo diagram, the world to run). The
    scenario's freshness limits are relaxed (rehearsal_scenario)."""
    scenario = rehearsal_scenario(scenario)
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    hwsim = builder.AddNamedSystem("hwsim", HwSim(scenario, lcm=lcm))
    body = int(hwsim.station.object_body(instance).index())
    built = build_single_demo_diagram(scenario, trainer, config, instance=instance, hardware=True, lcm=lcm,
                                      judged_body=body)
    builder.AddNamedSystem("single_demo", built.diagram)
    builder.Connect(hwsim.GetOutputPort(HWSIM_TRUE_BODY_POSES), built.diagram.GetInputPort(TRUE_BODY_POSES))
    diagram = builder.Build()
    diagram.set_name(f"rehearsal_{scenario.arm}")
    return built, SimulatedWorld(diagram, hwsim.station)


def build_process_rehearsal(scenario: Scenario, instance: str, trainer: BackgroundTrainer | None = None,
                            config: SingleDemoConfig = SingleDemoConfig(),
                            meshcat=None) -> tuple[SingleDemoDiagram, HwsimProcessWorld]:
    """The hardware single-demo diagram on the scenario's bus (its hardware.lcm_url) for hwsim in
    ANOTHER process (hwsim/process.py, or one the user started with the same scenario): the
    world is reached over hwsim's world channel. Freshness limits relaxed as above."""
    scenario = rehearsal_scenario(scenario)
    lcm = make_lcm(scenario.hardware)
    built = build_single_demo_diagram(scenario, trainer, config, instance=instance, meshcat=meshcat, hardware=True,
                                      lcm=lcm, judged_body=0)
    return built, HwsimProcessWorld(built.diagram, RemoteWorld(lcm), instance)
