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

from graspdiagram.harness.imitation_setup import simulated_imitation
from graspdiagram.harness.scenarios import tabletop_scenario
from graspdiagram.imitation.diagram import ImitationConfig, Voice
from graspdiagram.imitation.models import load_models
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.voice import VoiceMode, person_voice
from graspdiagram.store import ObjectStore

parser = argparse.ArgumentParser()
parser.add_argument("--short", action="store_true", help="headless, text commands, one object")
args = parser.parse_args()
voice = VoiceMode.TEXT if args.short else VoiceMode.CLIPS

# The objects start set aside on the table's far side; the person moves them into view.
scenario = tabletop_scenario(Scenario(arm="gen3"), ["mug", "banana", "small_box"])
meshcat = None if args.short else StartMeshcat()
with tempfile.TemporaryDirectory() as tmp:
    models = load_models(ObjectStore(Path(tmp) / "objects.db"), audio=voice is not VoiceMode.TEXT)
    config = ImitationConfig(voice=Voice.TEXT if voice is VoiceMode.TEXT else Voice.AUDIO)
    sim = simulated_imitation(scenario, models, person_voice(voice), config, meshcat=meshcat)
    if meshcat is not None:
        print("watch at", meshcat.web_url())

    rng = np.random.default_rng(0)
    sim.session.arrange(sim.person.teach_layout("mug", rng))  # the mug alone in view
    print(sim.session.learn("mug").message)  # "learn the mug" + the person's pinch
    sim.session.arrange(sim.person.clutter_layout(["banana", "small_box", "mug"], rng))
    row = sim.session.pick("mug")  # "pick up the mug"
    print(row.message, "| lifted:", row.picked, "| grip error (cm):", row.grip_error_cm)
