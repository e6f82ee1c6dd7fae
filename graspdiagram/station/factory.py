"""make_station: the one entry point that builds a station (simulated today; hardware next) for a scenario."""

from __future__ import annotations

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import Scenario
from graspdiagram.station.sim_station import SimStation


def make_station(scenario: Scenario, meshcat=None, hardware: bool = False):
    """A Diagram with the ports in graspdiagram.station.ports, for the scenario's arm.

    hardware=False simulates the arm (MultibodyPlant, SceneGraph, VTK wrist camera);
    hardware=True will drive the real arm through its LCM driver with the same ports.
    """
    if hardware:
        raise GraspDiagramError(
            "the hardware station (LCM drivers for Panda and Gen3) is not built yet",
            "run in simulation (hardware=False); the hardware swap is a planned issue",
        )
    return SimStation(scenario, meshcat=meshcat)
