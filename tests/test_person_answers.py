"""The simulated person's answers to the robot's questions (simulated/voice.py): "yes" when the
robot's reading sounds like the name said (or names the object meant), else the name again,
alone and slowly, from the shipped answer clips or espeak-ng."""

from __future__ import annotations

import pytest

from graspdiagram.language.audio import AudioClip
from graspdiagram.language.interpret import Interpretation
from graspdiagram.language.voice_clips import load_manifest
from graspdiagram.simulated.voice import PersonVoice, VoiceMode, accepts, answer_words


def question(confirms: str, obj: str = "", match: str | None = None, options=()) -> Interpretation:
    return Interpretation(text="", intent="confirm", object=obj, match=match, confirms=confirms, options=options,
                          message="?")


def test_the_person_says_yes_to_a_reading_that_sounds_like_the_name_else_the_name_again():
    assert accepts("metro gnome", "metronome") and accepts("Tea-Kettle", "tea kettle")
    assert not accepts("material", "metronome") and not accepts("", "metronome")
    assert answer_words(question("learn", "metro gnome"), "metronome") == "yes"
    assert answer_words(question("learn", "battery"), "metronome") == "metronome"
    # a pick: yes only for the object meant (by its stored name), the name otherwise
    assert answer_words(question("pick", match="metro gnome"), "metronome", meant="metro gnome") == "yes"
    assert answer_words(question("pick", match="mug"), "jug", meant="jug") == "jug"
    assert answer_words(question("pick", options=("red marker", "blue marker")), "red marker", "red marker") == \
        "red marker"


def test_text_and_shipped_clip_answers():
    text = PersonVoice(VoiceMode.TEXT)
    assert text.answer(question("learn", "bananas"), "banana") == "yes"
    assert text.answer(question("learn", "bandana"), "banana") == "banana"
    manifest = load_manifest()
    clips = PersonVoice(VoiceMode.CLIPS, manifest=manifest)
    said = clips.answer(question("learn", "battle"), "bottle", turn=1)
    assert isinstance(said, AudioClip) and said.seconds < 3.0
    name = clips.name("bottle")
    assert name == manifest.config.heldout.name("bottle") != "bottle"  # an eval object's held-out name
    request_voice = manifest.clips("learn", "bottle")[0].voice
    assert manifest.answer_clip(name, request_voice, "bottle") is not None
    yes = clips.answer(question("learn", name), "bottle", turn=2)
    assert isinstance(yes, AudioClip)


def test_without_a_clip_or_espeak_the_answer_is_a_clear_error(monkeypatch):
    from graspdiagram.errors import GraspDiagramError

    manifest = load_manifest()
    voice = PersonVoice(VoiceMode.CLIPS, manifest=manifest)
    monkeypatch.setattr(type(manifest), "answer_clip", lambda self, *a: None)
    with pytest.raises(GraspDiagramError, match="no shipped answer clip"):
        voice.answer(question("learn", "x"), "mug")
