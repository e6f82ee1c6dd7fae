"""Pick a learned object from a script: teach it once into an object store on disk, then, in a
new diagram, ask for it by name and read the outcome.

    python examples/pick_learned_object.py [--store objects.db] [--short]
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np

from graspdiagram.bench.imitation import bench_scenario
from graspdiagram.commands.imitation import load_models, person_voice
from graspdiagram.imitation.diagram import ImitationConfig, Voice, build_imitation_diagram
from graspdiagram.imitation.session import ImitationSession
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.hand import hand_model_path
from graspdiagram.simulated.person import SimulatedPerson
from graspdiagram.store import ObjectStore

parser = argparse.ArgumentParser()
parser.add_argument("--store", type=Path, help="object store file (default: a temporary one)")
parser.add_argument("--short", action="store_true", help="text commands (no speech recognition)")
args = parser.parse_args()
voice = "text" if args.short else "clips"


def session_on(store_path: Path) -> tuple[ImitationSession, SimulatedPerson]:
    scenario = bench_scenario(Scenario(arm="gen3"), ["small_box", "banana"])
    models = load_models(ObjectStore(store_path), voice)
    config = ImitationConfig(voice=Voice.TEXT if voice == "text" else Voice.AUDIO)
    built = build_imitation_diagram(scenario, models, config, hand_model_file=str(hand_model_path()))
    person = SimulatedPerson(built.station, built.hand_model, scenario.placement.workspace, person_voice(voice))
    return ImitationSession(built, scenario, person), person


with tempfile.TemporaryDirectory() as tmp:
    store = args.store or Path(tmp) / "objects.db"
    rng = np.random.default_rng(1)
    session, person = session_on(store)
    session.arrange(person.teach_layout("small_box", rng))
    print("taught:", session.learn("small_box").message)

    session, person = session_on(store)  # a new diagram: the store remembers the box
    session.arrange(person.clutter_layout(["banana", "small_box"], rng))
    row = session.pick("small_box")
    print("asked:", row.heard, "->", row.result, row.message)
    raise SystemExit(0 if row.success else 1)
