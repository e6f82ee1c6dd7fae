"""Speech recognition on real synthesized speech (espeak-ng): 2 voices x 2 speeds, clean and noisy.

The check is the one that matters downstream: the intent and the object derived from the
transcript. Clips are deterministic (espeak-ng output, seeded noise, beam search).
"""

from __future__ import annotations

import numpy as np
import pytest

from graspdiagram.bench.voice import add_noise, command_is_right, espeak_path, synthesize, SpokenCommand
from graspdiagram.errors import ModelFileError
from graspdiagram.language.asr import Recognizer, WhisperConfig, WhisperRecognizer, check_whisper_dir
from graspdiagram.language.interpret import interpret_hypotheses

needs_espeak = pytest.mark.skipif(espeak_path() is None,
                                  reason="espeak-ng is not installed (apt-get install espeak-ng; CI does)")

KNOWN = ["screwdriver", "toy", "spoon", "red mug", "hammer", "water bottle"]
COMMANDS = [  # (text, intent, object): the paper's three phrasings (seed 000, III and III-B)
    ("please robot, pick up the screwdriver", "pick", "screwdriver"),
    ("Could you pick up the toy?", "pick", "toy"),
    ("robot, learn screwdriver", "learn", "screwdriver"),
]
VOICES = ["en-us", "en-gb+f3"]
SPEEDS = [150, 185]


@pytest.fixture(scope="module")
def recognizer():
    return WhisperRecognizer()


@pytest.fixture(scope="module")
def known():
    from graspdiagram.language.semantic import default_encoder

    encoder = default_encoder()
    return KNOWN, encoder.encode(KNOWN), encoder


def hear(recognizer, known, clip, learning: str | None = None):
    """A learn command names an object the store does not hold yet: not among the hotwords."""
    names, embeddings, encoder = known
    transcript = recognizer.transcribe(clip, hotwords=[n for n in names if n != learning])
    return transcript, interpret_hypotheses([transcript.text, *transcript.alternatives], names, embeddings,
                                            encoder=encoder)


def test_whisper_is_a_recognizer(recognizer):
    assert isinstance(recognizer, Recognizer)
    assert recognizer.name == "whisper:tiny.en"


def test_missing_or_incomplete_model_folder(tmp_path):
    with pytest.raises(ModelFileError, match="does not exist"):
        WhisperRecognizer(WhisperConfig(model_dir=str(tmp_path / "nowhere")))
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(ModelFileError, match="lacks model.bin"):
        check_whisper_dir(tmp_path)


@needs_espeak
@pytest.mark.parametrize("voice", VOICES)
@pytest.mark.parametrize("wpm", SPEEDS)
def test_clean_commands(recognizer, known, voice, wpm):
    wrong = []
    for text, intent, obj in COMMANDS:
        transcript, result = hear(recognizer, known, synthesize(text, voice, wpm),
                                  learning=obj if intent == "learn" else None)
        if not command_is_right(SpokenCommand(text, intent, obj, voice, wpm, None), result):
            wrong.append((text, transcript.text, result.intent, result.object, result.match))
    assert wrong == []


@needs_espeak
@pytest.mark.parametrize("voice", VOICES)
def test_noisy_commands(recognizer, known, voice):
    # Picks only: under noise a learn command's brand-new name is often misheard (no hotword
    # can help it); the voice benchmark measures that rate instead of a test hiding it.
    rng = np.random.default_rng(7)
    wrong = []
    for text, intent, obj in COMMANDS[:2]:
        clip = add_noise(synthesize(text, voice, 160), 15.0, rng)
        transcript, result = hear(recognizer, known, clip, learning=obj if intent == "learn" else None)
        if not command_is_right(SpokenCommand(text, intent, obj, voice, 160, 15.0), result):
            wrong.append((text, transcript.text, result.intent, result.object, result.match))
    assert wrong == []


@needs_espeak
def test_learned_names_are_heard_through_hotwords(recognizer):
    """Names the model rarely hears come out right once they are in the store."""
    from graspdiagram.language.semantic import default_encoder

    names = ["kettlebell", "ukulele", "spork", "toy"]
    encoder = default_encoder()
    embeddings = encoder.encode(names)
    for name in names[:3]:
        clip = synthesize(f"please robot, pick up the {name}", "en-us", 160)
        transcript = recognizer.transcribe(clip, hotwords=names)
        result = interpret_hypotheses([transcript.text, *transcript.alternatives], names, embeddings,
                                      encoder=encoder)
        assert result.match == name, transcript


@needs_espeak
def test_transcript_fields(recognizer):
    clip = synthesize("please robot, pick up the hammer", "en-us", 175)
    transcript = recognizer.transcribe(clip, hotwords=["hammer", "toy"])
    assert "hammer" in transcript.text.lower()
    assert transcript.seconds > 0 and 0.0 <= transcript.no_speech_prob <= 1.0
    assert all(isinstance(t, str) for t in transcript.alternatives)
