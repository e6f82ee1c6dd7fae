"""The robot station: one arm, its gripper and wrist camera, simulated or real, same ports."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from graspdiagram.scenario import Scenario


def make_station(scenario: "Scenario", meshcat=None, hardware: bool = False):
    """A Diagram with the ports in graspdiagram.station.ports, for the scenario's arm.

    hardware=False simulates the arm (MultibodyPlant, SceneGraph, VTK wrist camera);
    hardware=True will drive the real arm through its LCM driver with the same ports.
    """
    if hardware:
        from graspdiagram.errors import GraspDiagramError

        raise GraspDiagramError(
            "the hardware station (LCM drivers for Panda and Gen3) is not built yet",
            "run in simulation (hardware=False); the hardware swap is a planned issue",
        )
    from graspdiagram.station.sim_station import SimStation

    return SimStation(scenario, meshcat=meshcat)
