"""A Simulator for a diagram around a station, set up by the scenario's SimulatorConfig."""

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from graspdiagram.scenario import Scenario


def make_simulator(diagram, scenario: Scenario, watched: bool = False) -> Simulator:
    """Simulator with ApplySimulatorConfig(scenario.simulator_config). A watched run (meshcat
    open) where the scenario leaves target_realtime_rate at 0 (as fast as possible) runs in
    real time instead, so the viewer shows the motion as it would happen."""
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    if watched and scenario.simulator_config.target_realtime_rate == 0:
        simulator.set_target_realtime_rate(1.0)
    return simulator
