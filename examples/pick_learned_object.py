"""Pick a learned object from a script: teach it once into an object store on disk, then, in a
new diagram, ask for it by name and read the outcome.

    python examples/pick_learned_object.py [--store objects.db] [--short]
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np

from graspdiagram.harness.imitation_setup import SimulatedImitation, simulated_imitation
from graspdiagram.harness.scenarios import tabletop_scenario
from graspdiagram.imitation.diagram import ImitationConfig, Voice
from graspdiagram.imitation.models import load_models
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.voice import VoiceMode, person_voice
from graspdiagram.store import ObjectStore

parser = argparse.ArgumentParser()
parser.add_argument("--store", type=Path, help="object store file (default: a temporary one)")
parser.add_argument("--short", action="store_true", help="text commands (no speech recognition)")
args = parser.parse_args()
voice = VoiceMode.TEXT if args.short else VoiceMode.CLIPS


def session_on(store_path: Path) -> SimulatedImitation:
    scenario = tabletop_scenario(Scenario(arm="gen3"), ["small_box", "banana"])
    models = load_models(ObjectStore(store_path), audio=voice is not VoiceMode.TEXT)
    config = ImitationConfig(voice=Voice.TEXT if voice is VoiceMode.TEXT else Voice.AUDIO)
    return simulated_imitation(scenario, models, person_voice(voice), config)


with tempfile.TemporaryDirectory() as tmp:
    store = args.store or Path(tmp) / "objects.db"
    rng = np.random.default_rng(1)
    sim = session_on(store)
    sim.session.arrange(sim.person.teach_layout("small_box", rng))
    print("taught:", sim.session.learn("small_box").message)

    sim = session_on(store)  # a new diagram: the store remembers the box
    sim.session.arrange(sim.person.clutter_layout(["banana", "small_box"], rng))
    row = sim.session.pick("small_box")
    print("asked:", row.heard, "->", row.result, row.message)
    print("judged:", row.judge, "| lifted:", row.picked)
    raise SystemExit(0 if row.success else 1)
