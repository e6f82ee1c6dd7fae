"""Build the imitation diagram once and run it in meshcat: the simulated person teaches an
object by voice and demonstration, then asks for it back in clutter.

    python examples/imitation_in_meshcat.py            # opens meshcat (http://localhost:7000)
    python examples/imitation_in_meshcat.py --short    # headless, text commands (what the tests run)
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np
from pydrake.geometry import StartMeshcat

from graspdiagram.bench.imitation import bench_scenario
from graspdiagram.commands.imitation import load_models, person_voice
from graspdiagram.imitation.diagram import ImitationConfig, Voice, build_imitation_diagram
from graspdiagram.imitation.session import ImitationSession
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.hand import hand_model_path
from graspdiagram.simulated.person import SimulatedPerson
from graspdiagram.store import ObjectStore

parser = argparse.ArgumentParser()
parser.add_argument("--short", action="store_true", help="headless, text commands, one object")
args = parser.parse_args()
voice = "text" if args.short else "clips"

# The objects start set aside on the table's far side; the person moves them into view.
scenario = bench_scenario(Scenario(arm="gen3"), ["mug", "banana", "small_box"])
meshcat = None if args.short else StartMeshcat()
with tempfile.TemporaryDirectory() as tmp:
    models = load_models(ObjectStore(Path(tmp) / "objects.db"), voice)  # Whisper, CP-CVV, encoder
    built = build_imitation_diagram(scenario, models, ImitationConfig(voice=Voice(voice if voice == "text" else "audio")),
                                    meshcat=meshcat, hand_model_file=str(hand_model_path()))
    person = SimulatedPerson(built.station, built.hand_model, scenario.placement.workspace, person_voice(voice))
    session = ImitationSession(built, scenario, person, watched=meshcat is not None)
    if meshcat is not None:
        print("watch at", meshcat.web_url())

    rng = np.random.default_rng(0)
    session.arrange(person.teach_layout("mug", rng))  # the mug alone in view
    print(session.learn("mug").message)  # "learn the mug" + the person's pinch
    session.arrange(person.clutter_layout(["banana", "small_box", "mug"], rng))
    row = session.pick("mug")  # "pick up the mug"
    print(row.message, "| lifted:", row.picked, "| grip error (cm):", row.grip_error_cm)
