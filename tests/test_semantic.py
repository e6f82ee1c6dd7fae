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


# ---- names heard, not guessed: matching by sound, questions that converge ------------------------


def test_a_pick_finds_a_name_learned_in_another_spelling_by_sound(encoder):
    from graspdiagram.language.interpret import resolve_pick
    from graspdiagram.language.pronounce import make_key

    names = ["metro gnome", "battery", "mug"]
    keys = [make_key("metro gnome", ["metronome"]), "", ""]
    E = encoder.encode(names)
    found = resolve_pick("metronome", names, E, keys, encoder=encoder)
    assert found.name == "metro gnome" and found.sound >= 0.75
    # with no key stored, the spelling's own phonemes still sound alike
    assert resolve_pick("metronome", names, E, encoder=encoder).name == "metro gnome"
    # ... and a name that sounds like nothing stored stays unknown
    unknown = resolve_pick("material", names, E, keys, encoder=encoder)
    assert unknown.name is None and "unknown object 'material'" in unknown.message


def test_a_name_several_stored_names_hold_asks_which(encoder):
    from graspdiagram.language.interpret import holders, resolve_pick

    names = ["marker", "red marker", "blue marker", "mug"]
    E = encoder.encode(names)
    assert holders("marker", names) == ["marker", "red marker", "blue marker"]
    which = resolve_pick("marker", names, E, encoder=encoder)
    assert which.name is None and which.options == ("marker", "red marker", "blue marker")
    assert resolve_pick("red marker", names, E, encoder=encoder).name == "red marker"
    got = interpret_transcript(Transcript("Pick up the marker.", rescored=True), names, E, encoder=encoder)
    assert (got.intent, got.confirms, got.options) == ("confirm", "pick", ("marker", "red marker", "blue marker"))
    assert got.message == "which one: the marker or the red marker or the blue marker?"
    answer = interpret_answer(got, Transcript("The red marker."), names, E, encoder=encoder)
    assert (answer.intent, answer.match, answer.ok) == ("pick", "red marker", True)
    refused = interpret_transcript(Transcript("Pick up the marker.", rescored=True), names, E, encoder=encoder,
                                   confirm=None)
    assert not refused.ok and refused.match is None


def test_a_learns_readings_converge_and_the_turned_down_ones_are_not_asked_again(encoder, embeddings):
    from graspdiagram.language.interpret import name_alone

    assert [name_alone(t) for t in ("The metronome.", "I said metronome", "No, that's wrong.", "What?")] == \
        ["metronome", "metronome", "", ""]
    asked = interpret_transcript(Transcript("Robot, learn the material.", rescored=True, object_kind=LISTED, margin=5.0,
                                            sounds_heard=0.4), NAMES, embeddings, encoder=encoder)
    assert (asked.intent, asked.object, asked.turn) == ("confirm", "material", 1)  # not heard word for word
    # the name again, alone: asked about in turn
    again = interpret_answer(asked, Transcript("Metro gnome."), NAMES, embeddings, encoder=encoder)
    assert (again.intent, again.object, again.rejected, again.turn) == ("confirm", "metro gnome", ("material",), 2)
    assert again.message == "did you say 'metro gnome'? (yes / no)"
    # heard the turned-down reading again: no question about it, but a request to say it again
    same = interpret_answer(again, Transcript("Metro gnome."), NAMES, embeddings, encoder=encoder)
    assert same.intent == "confirm" and "again" in same.message and same.turn == 3
    assert set(same.rejected) == {"material", "metro gnome"}
    done = interpret_answer(again, Transcript("Yes."), NAMES, embeddings, encoder=encoder)
    assert (done.intent, done.object, done.ok) == ("learn", "metro gnome", True)
    # the questions are bounded
    last = interpret_answer(same, Transcript("Metronome."), NAMES, embeddings, encoder=encoder,
                            confirm=ConfirmConfig(max_turns=3))
    assert (last.intent, last.ok) == ("unknown", False) and "not made out" in last.message


def test_unsure_commands_are_asked_about_rather_than_refused(encoder, embeddings):
    # no verb made out, a stored name heard
    got = interpret_transcript(Transcript("Robot, please catch the hammer.", rescored=True), NAMES, embeddings,
                               encoder=encoder)
    assert (got.intent, got.confirms, got.match) == ("confirm", "pick", "hammer")
    assert interpret_answer(got, Transcript("Yes."), NAMES, embeddings, encoder=encoder).match == "hammer"
    # ... but never a negated command
    negated = interpret_transcript(Transcript("Don't pick up the hammer.", rescored=True), NAMES, embeddings,
                                   encoder=encoder)
    assert negated.intent == "unknown" and not negated.ok
    # a command without an object
    what = interpret_transcript(Transcript("Robot, learn this object.", rescored=True), NAMES, embeddings,
                                encoder=encoder)
    assert (what.intent, what.confirms, what.message) == ("confirm", "learn", "what is the object called?")
    which = interpret_transcript(Transcript("Pick up the object, please.", rescored=True), NAMES, embeddings,
                                 encoder=encoder)
    assert (which.confirms, which.message) == ("pick", "which object should I pick up?")
    assert interpret_answer(which, Transcript("The spoon."), NAMES, embeddings, encoder=encoder).match == "spoon"
    # a learn of a name already stored is asked about (a mishearing is likelier than teaching it again)
    again = interpret_transcript(Transcript("Learn the hammer.", rescored=True, object_kind=LISTED, margin=5.0,
                                            sounds_heard=1.0), NAMES, embeddings, encoder=encoder)
    assert again.intent == "confirm"
    # a pick of a name near a stored one: "did you mean ...?"
    near = interpret_transcript(Transcript("Pick up the hammers.", rescored=True), NAMES, embeddings, encoder=encoder)
    assert near.ok or near.intent == "confirm"


def test_commands_the_beam_did_not_hear_are_asked_about(encoder, embeddings):
    from graspdiagram.language.interpret import listed_by_sound

    # put in a plain frame by the rescoring: "Come here, come here." -> "Give me the hammer."
    framed = interpret_transcript(Transcript("Give me the hammer.", rescored=True, framed=True), NAMES, embeddings,
                                  encoder=encoder)
    assert (framed.intent, framed.confirms, framed.match) == ("confirm", "pick", "hammer")
    # a command where an answer was expected ("Take a toll." -> "Take the hammer.") is asked about too
    asked = interpret_transcript(Transcript("Robot, learn the matronome.", rescored=True, object_kind=HEARD,
                                            margin=5.0), NAMES, embeddings, encoder=encoder)
    other = interpret_answer(asked, Transcript("Take the hammer.", rescored=True), NAMES, embeddings, encoder=encoder)
    assert (other.intent, other.match) == ("confirm", "hammer")
    # the vocabulary helps a name's spelling only where it sounds like every reading heard
    assert listed_by_sound(["butter nife", "buttered knife"], 0.65) == "butter knife"
    assert listed_by_sound(["material", "metro gnome"], 0.65) is None
    assert listed_by_sound(["hand rush"], 0.65) is None  # one reading is not enough
