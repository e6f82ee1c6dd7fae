"""A simulated imitation session put together: the models timed, the diagram built with the
simulated person's hand, the person and the session (the demo, the bench, the examples and the
tests all start here)."""

from __future__ import annotations

from dataclasses import dataclass

from graspdiagram.harness.imitation_session import ImitationSession, SessionConfig
from graspdiagram.harness.timing import ModelTimers, timed_models
from graspdiagram.imitation.diagram import ImitationConfig, ImitationDiagram, Models, build_imitation_diagram
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.hand import hand_model_path
from graspdiagram.simulated.person import PersonConfig, SimulatedPerson
from graspdiagram.simulated.voice import PersonVoice


@dataclass
class SimulatedImitation:
    built: ImitationDiagram
    person: SimulatedPerson
    session: ImitationSession
    timers: ModelTimers


def simulated_imitation(scenario: Scenario, models: Models, voice: PersonVoice,
                        config: ImitationConfig | None = None, person: PersonConfig | None = None,
                        session: SessionConfig | None = None, meshcat=None) -> SimulatedImitation:
    """The imitation diagram for `scenario` (e.g. harness/scenarios.py's tabletop_scenario) on
    the simulated station with the person's hand; its models' calls timed."""
    timed, timers = timed_models(models)
    built = build_imitation_diagram(scenario, timed, config, meshcat=meshcat, hand_model_file=str(hand_model_path()))
    simulated = SimulatedPerson(built.station, built.hand_model, scenario.placement.workspace, voice, person)
    run = ImitationSession(built, scenario, simulated, session, watched=meshcat is not None, timers=timers)
    return SimulatedImitation(built, simulated, run, timers)
