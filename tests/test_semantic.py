"""Semantic object match (all-MiniLM-L6-v2, offline): synonyms accepted, unrelated rejected at 0.6."""

from __future__ import annotations

import numpy as np
import pytest

from graspdiagram.errors import ModelFileError, UnknownObjectError
from graspdiagram.language import semantic
from graspdiagram.language.asr import HEARD, LISTED, Transcript
from graspdiagram.language.interpret import (ConfirmConfig, interpret, interpret_answer, interpret_hypotheses,
                                             interpret_transcript)

NAMES = ["screwdriver", "toy", "spoon", "red mug", "tennis ball", "water bottle", "hammer",
         "teddy bear", "scissors", "remote control"]


@pytest.fixture(scope="module")
def encoder():
    return semantic.default_encoder()


@pytest.fixture(scope="module")
def embeddings(encoder):
    return encoder.encode(NAMES)


def test_embeddings_are_unit_vectors(encoder, embeddings):
    assert embeddings.shape == (len(NAMES), 384) and embeddings.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(embeddings, axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(encoder.encode_one("spoon"), embeddings[2], atol=1e-6)  # deterministic
    assert encoder.model_id == "all-MiniLM-L6-v2"


@pytest.mark.parametrize("phrase,expected", [
    ("screwdriver", "screwdriver"), ("screw driver", "screwdriver"), ("screwdrivers", "screwdriver"),
    ("the red mug", "red mug"), ("mug", "red mug"), ("ball", "tennis ball"),
    ("plush bear", "teddy bear"), ("stuffed animal", "teddy bear"), ("bottle", "water bottle"),
    ("tv remote", "remote control"), ("hammers", "hammer"), ("toy car", "toy"),
])
def test_synonyms_and_variants_are_accepted(phrase, expected, encoder, embeddings):
    found = semantic.match(phrase, NAMES, embeddings, encoder=encoder)
    assert found.name == expected and found.similarity >= 0.6
    assert found.runner_up != expected and found.runner_up_similarity < found.similarity


@pytest.mark.parametrize("phrase", ["laptop", "banana", "sponge", "mallet", "fork", "knife", "clicker",
                                    "car keys", "potted plant"])
def test_unrelated_names_are_rejected(phrase, encoder, embeddings):
    with pytest.raises(UnknownObjectError) as err:
        semantic.match(phrase, NAMES, embeddings, encoder=encoder)
    assert f"unknown object '{phrase}'; known objects: screwdriver, toy" in err.value.problem
    assert err.value.fix


def test_threshold_is_configurable(encoder, embeddings):
    similarity = semantic.match("mug", NAMES, embeddings, encoder=encoder).similarity
    with pytest.raises(UnknownObjectError):
        semantic.match("mug", NAMES, embeddings, threshold=similarity + 0.01, encoder=encoder)
    assert semantic.match("knife", NAMES, embeddings, threshold=0.3, encoder=encoder).name == "scissors"


def test_no_known_objects_and_no_phrase(encoder):
    with pytest.raises(UnknownObjectError, match="known objects: none"):
        semantic.match("mug", [], np.zeros((0, 384), np.float32), encoder=encoder)
    with pytest.raises(UnknownObjectError, match="no object was named"):
        semantic.match("  ", NAMES, np.zeros((len(NAMES), 384), np.float32), encoder=encoder)


def test_embeddings_of_another_encoder_are_refused(encoder):
    with pytest.raises(ModelFileError, match="re-encode"):
        semantic.match("mug", ["mug"], np.ones((1, 12), np.float32), encoder=encoder)


def test_missing_model_folder(tmp_path):
    with pytest.raises(ModelFileError, match="holds no model"):
        semantic.SentenceEncoder(tmp_path)


def test_interpret_pick_learn_unknown(encoder, embeddings):
    pick = interpret("Could you pick up the teddy?", NAMES, embeddings, encoder=encoder)
    assert (pick.intent, pick.match, pick.ok) == ("pick", "teddy bear", True) and pick.similarity > 0.6
    learn = interpret("robot, learn the stapler", NAMES, embeddings, encoder=encoder)
    assert (learn.intent, learn.object, learn.ok, learn.match) == ("learn", "stapler", True, None)
    unknown = interpret("please pick up the laptop", NAMES, embeddings, encoder=encoder)
    assert not unknown.ok and unknown.match is None and "unknown object 'laptop'" in unknown.message
    assert unknown.similarity is not None and unknown.similarity < 0.6
    nothing = interpret("what a nice day", NAMES, embeddings, encoder=encoder)
    assert nothing.intent == "unknown" and not nothing.ok


def test_runner_up_hypotheses(encoder, embeddings):
    # The best text cannot be acted on; a runner-up from the same beam can.
    chosen = interpret_hypotheses(["Robot, clamp the hammer.", "Robot, grab the hammer."], NAMES,
                                  embeddings, encoder=encoder)
    assert (chosen.intent, chosen.match) == ("pick", "hammer")
    # A runner-up never changes an understood intent ...
    kept = interpret_hypotheses(["Robot, learn the laptop.", "Robot, pick up the hammer."], NAMES,
                                embeddings, encoder=encoder)
    assert (kept.intent, kept.object) == ("learn", "laptop")
    # ... and the best text wins when it can be acted on.
    first = interpret_hypotheses(["pick up the spoon", "pick up the hammer"], NAMES, embeddings, encoder=encoder)
    assert first.match == "spoon"


def test_unsure_names_are_asked_about_before_acting(encoder, embeddings):
    # A learn of a name in no list is asked about; one of a listed name, or with the
    # confirmation off, is carried out as heard.
    unlisted = Transcript("Robot, learn the matronome.", rescored=True, object_kind=HEARD, margin=5.0)
    asked = interpret_transcript(unlisted, NAMES, embeddings, encoder=encoder)
    assert (asked.intent, asked.confirms, asked.object, asked.ok) == ("confirm", "learn", "matronome", False)
    assert asked.message == "did you say 'matronome'? (yes / no)"
    listed = Transcript("Robot, learn the stapler.", rescored=True, object_kind=LISTED, margin=5.0)
    assert interpret_transcript(listed, NAMES, embeddings, encoder=encoder).ok
    assert interpret_transcript(unlisted, NAMES, embeddings, encoder=encoder, confirm=None).ok
    # ... a learn whose lead over another name is small, when a margin is asked for
    close = Transcript("Robot, learn the stapler.", rescored=True, object_kind=LISTED, margin=0.5)
    assert interpret_transcript(close, NAMES, embeddings, encoder=encoder,
                                confirm=ConfirmConfig(learn_margin=1.0)).intent == "confirm"
    assert interpret_transcript(close, NAMES, embeddings, encoder=encoder,
                                confirm=ConfirmConfig(learn_margin=0.4)).intent == "learn"
    # The answer: yes learns the name asked about, no drops it, a new command replaces it.
    yes = interpret_answer(asked, Transcript("Yes, that's right."), NAMES, embeddings, encoder=encoder)
    assert (yes.intent, yes.object, yes.ok, yes.confirms) == ("learn", "matronome", True, "")
    no = interpret_answer(asked, Transcript("No."), NAMES, embeddings, encoder=encoder)
    assert (no.intent, no.ok) == ("unknown", False) and "say the command again" in no.message
    other = interpret_answer(asked, Transcript("Pick up the hammer."), NAMES, embeddings, encoder=encoder)
    assert (other.intent, other.match, other.ok) == ("pick", "hammer", True)
    again = interpret_answer(asked, Transcript("What?"), NAMES, embeddings, encoder=encoder)
    assert again.intent == "confirm" and again.confirms == "learn" and not again.ok
    assert again.message == "please answer yes or no, or say the name: did you say 'matronome'? (yes / no)"
    assert interpret_answer(again, Transcript("Hmm."), NAMES, embeddings, encoder=encoder).message == again.message
    assert interpret_answer(again, Transcript("Yes."), NAMES, embeddings, encoder=encoder).object == "matronome"
    # Not rescored: no confidence to go by, nothing is asked.
    free = interpret_transcript(Transcript("Robot, learn the matronome."), NAMES, embeddings, encoder=encoder)
    assert (free.intent, free.ok) == ("learn", True)
