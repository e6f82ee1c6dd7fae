"""The imitation session's questions end to end: the robot asks "did you say X?", the simulated
person answers as a person would ("yes", or the name again, alone), the turns are counted and
the learned name is the one the person confirmed; its pronunciation key reaches the store."""

import numpy as np
import pytest

from graspdiagram.harness.imitation_session import SessionConfig
from graspdiagram.harness.imitation_setup import simulated_imitation
from graspdiagram.harness.scenarios import tabletop_scenario
from graspdiagram.imitation.diagram import ImitationConfig, Voice
from graspdiagram.imitation.models import load_models
from graspdiagram.language.asr import HEARD, KNOWN, LISTED, Transcript
from graspdiagram.language.audio import AudioClip
from graspdiagram.language.pronounce import key_variants, phonemes
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.voice import PersonVoice, VoiceMode
from graspdiagram.store import ObjectStore


def _clip(text: str) -> AudioClip:
    rng = np.random.default_rng(len(text))
    samples = np.concatenate([np.zeros(4000), 0.3 * rng.standard_normal(12000), np.zeros(4000)]).astype(np.float32)
    return AudioClip(samples, 16000, source=text)


class _Mishears:
    """Hears each clip as the words it carries (`source`), except that the first time it hears
    the learn of 'metronome' it hears 'material', a listed name that sounds like nothing said."""

    def __init__(self):
        self.first = True

    def transcribe(self, clip, hotwords=()):
        text = clip.source
        if "metronome" in text and text != "metronome" and self.first:
            self.first = False
            return Transcript(text=text.replace("metronome", "material"), rescored=True, object_kind=LISTED,
                              margin=5.0, sounds_heard=0.3, heard=text.replace("metronome", "material"))
        kind = HEARD if "metronome" in text else KNOWN
        return Transcript(text=text, heard=text, rescored=True, object_kind=kind, margin=5.0)


class _Says(PersonVoice):
    """The person's words (requests and answers) as clips that carry them; the mug is called 'metronome'."""

    def __init__(self):
        super().__init__(VoiceMode.TEXT)
        self.said = []

    def name(self, card_name):
        return "metronome" if card_name == "mug" else super().name(card_name)

    def request(self, intent, card_name, attempt=0):
        text = super().request(intent, card_name, attempt).replace("mug", "metronome")
        self.said.append(text)
        return _clip(text)

    def answer(self, question, card_name, turn=1, meant=None):
        words = super().answer(question, card_name, turn, meant)
        self.said.append(words)
        return _clip(words)


@pytest.mark.slow
def test_the_person_answers_the_robots_questions_and_the_turns_are_counted(tmp_path):
    scenario = tabletop_scenario(Scenario(arm="gen3"), ["mug"])
    store = ObjectStore(tmp_path / "objects.db")
    models = load_models(store, audio=False)
    models.recognizer = _Mishears()
    voice = _Says()
    sim = simulated_imitation(scenario, models, voice, ImitationConfig(voice=Voice.AUDIO),
                              session=SessionConfig(attempts=1, turns=4))
    session, person = sim.session, sim.person
    session.arrange(person.teach_layout("mug", np.random.default_rng(2)))
    row = session.learn("mug")
    # "did you say 'material'?" -> "metronome" (alone) -> "did you say 'metronome'?" -> "yes"
    assert voice.said[1:] == ["metronome", "yes"], voice.said
    assert row.turns == 2 and row.success and row.stored_name == "metronome", row.as_dict()
    assert store.object_names() == ["metronome"]
    session.settle(0.3)  # the interpreter records the learned name's key once the store has it
    key = store.pronunciations()["metronome"]
    assert phonemes("metronome") in key_variants(key)
