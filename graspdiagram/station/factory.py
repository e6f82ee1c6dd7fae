"""make_station: the one entry point that builds a station, simulated or hardware, for a scenario."""

from __future__ import annotations

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import Scenario
from graspdiagram.station.hardware.station import HardwareStation
from graspdiagram.station.sim_station import SimStation


def make_station(scenario: Scenario, meshcat=None, hardware: bool = False,
                 kinematic_models: dict[str, str] | None = None, render_on_demand: bool = False,
                 body_poses: bool = False, lcm=None):
    """A Diagram with the ports in graspdiagram.station.ports, for the scenario's arm.

    hardware=False simulates the arm (MultibodyPlant, SceneGraph, VTK wrist camera);
    hardware=True drives the real arm (or graspdiagram hwsim) through its LCM drivers with the
    same ports, on the bus and channels of scenario.hardware (or on `lcm`, e.g. an in-process
    memq bus shared with graspdiagram hwsim in a rehearsal); meshcat is not used there.
    kinematic_models, render_on_demand, body_poses (simulation only): see SimStation (the
    simulated person's hand; a wrist camera rendered when read; the plant's body poses for a
    simulated judge).
    """
    if hardware:
        if kinematic_models or body_poses:
            raise GraspDiagramError("kinematic models and true body poses exist only in simulation",
                                    "build the hardware station without kinematic_models or body_poses")
        return HardwareStation(scenario, lcm=lcm)
    return SimStation(scenario, meshcat=meshcat, kinematic_models=kinematic_models,
                      render_on_demand=render_on_demand, body_poses=body_poses)
