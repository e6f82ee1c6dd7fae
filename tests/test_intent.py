"""Intent parsing over a phrasing set: the paper's commands, ordinary variants, recognizer noise.

Most phrasings below appear nowhere in graspdiagram/language/intent.py (its docstring and
comments use: "robot, learn the red mug", "learn this: screwdriver", "could you pick up the
toy?", "grab the spoon please", "hand me the screwdriver", "pick the toy up", "don't pick up
the knife", "the red, shiny mug", "watch me grab the X", "this is called X").
"""

from __future__ import annotations

import pytest

from graspdiagram.language.intent import LEARN, PICK, UNKNOWN, parse_answer, parse_command, tokenize

PHRASINGS = [
    # the paper (seed 000, III and III-B)
    ("robot, learn screwdriver", LEARN, "screwdriver"),
    ("please robot, pick up the screwdriver", PICK, "screwdriver"),
    ("Could you pick up the toy?", PICK, "toy"),
    # the variants
    ("robot, learn the red mug", LEARN, "red mug"),
    ("learn this: screwdriver", LEARN, "screwdriver"),
    ("grab the spoon please", PICK, "spoon"),
    ("hand me the screwdriver", PICK, "screwdriver"),
    # recognizer output: capitals, punctuation, fillers
    ("Robot, learn the screwdriver.", LEARN, "screwdriver"),
    ("PICK UP THE SCREWDRIVER!!!", PICK, "screwdriver"),
    ("Um, robot, could you, uh, grab the tennis ball for me?", PICK, "tennis ball"),
    ("Robot learn screwdriver", LEARN, "screwdriver"),
    ("Okay robot... pick up the sponge.", PICK, "sponge"),
    ("Robot - pick up the stapler - thanks", PICK, "stapler"),
    ("Erm, learn the “paint brush”.", LEARN, "paint brush"),
    # polite questions and other pick verbs
    ("Hey robot, would you mind picking up the water bottle?", PICK, "water bottle"),
    ("Bring me the stapler, thanks.", PICK, "stapler"),
    ("I need the scissors.", PICK, "scissors"),
    ("Can I have the remote control, please?", PICK, "remote control"),
    ("Fetch the keys from the table.", PICK, "keys"),
    ("Get me a glass of water.", PICK, "glass of water"),
    ("Give me the pliers please robot.", PICK, "pliers"),
    ("Please pass the salt shaker.", PICK, "salt shaker"),
    ("Take the green apple, please.", PICK, "green apple"),
    ("Okay robot, take hold of the paint brush.", PICK, "paint brush"),
    ("Can you get the cup on the left?", PICK, "cup"),
    ("Lift the bowl.", PICK, "bowl"),
    ("I'd like the orange.", PICK, "orange"),
    ("could you please pick up my phone", PICK, "phone"),
    ("Would you hand over the calculator?", PICK, "calculator"),
    ("pick up the toy robot", PICK, "toy robot"),
    ("Alright, now grab the hammer, robot.", PICK, "hammer"),
    ("Grasp the bottle of shampoo.", PICK, "bottle of shampoo"),
    ("Pick the banana up.", PICK, "banana"),
    ("Robot, I want you to grab the tape measure and put it in the box.", PICK, "tape measure"),
    ("Robot, go ahead and fetch the USB cable", PICK, "usb cable"),
    ("Could you be so kind as to retrieve the wrench for me?", PICK, "wrench"),
    ("Please, robot, grab the red, shiny mug.", PICK, "red shiny mug"),
    ("Can you get to the hammer?", PICK, "hammer"),  # a common mishearing of "get the"
    ("Robot, pickup the t-shirt.", PICK, "t-shirt"),
    ("Robot, clamp the hammer.", PICK, "hammer"),
    # learn phrasings
    ("I want you to learn the coffee cup.", LEARN, "coffee cup"),
    ("Watch me grab the hammer.", LEARN, "hammer"),
    ("This is a wrench.", LEARN, "wrench"),
    ("This is called a tape measure.", LEARN, "tape measure"),
    ("Learn this object: teddy bear.", LEARN, "teddy bear"),
    ("Learn the new object called sponge.", LEARN, "sponge"),
    ("Remember this, it's a marker.", LEARN, "marker"),
    ("Memorize the blue box.", LEARN, "blue box"),
    ("learn how to pick up the mug", LEARN, "mug"),
    ("Let me show you how to hold the frying pan.", LEARN, "frying pan"),
    ("Here is the toothbrush.", LEARN, "toothbrush"),
    ("Robot, please learn what a stapler looks like.", LEARN, "stapler"),
    ("Learn the toy robot.", LEARN, "toy robot"),
    ("robot, register the new item: yellow duck", LEARN, "yellow duck"),
    ("I want to learn the mug.", LEARN, "mug"),
    ("Robot, learn this. Rubber duck.", LEARN, "rubber duck"),
    ("Robot, memorise the Allen key, please.", LEARN, "allen key"),
    ("New object: glue stick", LEARN, "glue stick"),
    ("Robot, this is my reading glasses case.", LEARN, "reading glasses case"),
    # not commands, or commands the robot must not act on
    ("Don't pick up the knife.", UNKNOWN, ""),
    ("No, do not grab that one!", UNKNOWN, ""),
    ("Robot, stop.", UNKNOWN, ""),
    ("What time is it?", UNKNOWN, ""),
    ("Thank you, robot.", UNKNOWN, ""),
    ("", UNKNOWN, ""),
    # a command without an object
    ("Pick it up.", PICK, ""),
    ("Robot, learn this.", LEARN, ""),
]


@pytest.mark.parametrize("text,intent,obj", PHRASINGS, ids=[p[0][:40] or "empty" for p in PHRASINGS])
def test_phrasing(text, intent, obj):
    command = parse_command(text)
    assert (command.intent, command.object) == (intent, obj), command
    assert command.text == text


def test_the_set_is_large_and_mostly_new():
    import inspect

    from graspdiagram.language import intent as module

    source = inspect.getsource(module).lower()
    unseen = [t for t, _, _ in PHRASINGS if t and t.lower().rstrip("?.!") not in source]
    assert len(PHRASINGS) >= 40
    assert len(unseen) >= len(PHRASINGS) // 2


def test_unknown_commands_say_why():
    assert "negated" in parse_command("Please don't grab the scissors").reason
    assert "no learn or pick verb" in parse_command("hello robot").reason
    assert parse_command("Pick it up").reason == "no object named"
    # function words alone are no name (a recognizer's filler for what it could not make out)
    for text in ("Remember, remember, not.", "Remember not.", "Learn this and that.", "Pick up the one."):
        assert parse_command(text).reason == "no object named", text


def test_a_repeated_verb_is_not_part_of_the_name():
    assert parse_command("Remember, remember the rubber duck.").object == "rubber duck"
    assert parse_command("pick up pick up the mug").object == "mug"
    assert parse_command("Pick up the pickle.").object == "pickle"


def test_tokenize_expands_contractions_and_drops_fillers():
    assert tokenize("Um, it's the robot's MUG... uh") == [",", "it", "is", "the", "robot's", "mug", ","]
    assert tokenize("don't") == ["do", "not"]


def test_verb_inflections():
    for text in ("grabbing the cup", "grabs the cup", "fetching the cup", "picking up the cup",
                 "taking the cup", "retrieves the cup"):
        assert parse_command(text).intent == PICK, text
    for text in ("learning the cup", "memorizing the cup", "studies the cup"):
        assert parse_command(text).intent == LEARN, text


@pytest.mark.parametrize("text,answer", [
    ("Yes.", "yes"), ("yes, that's right", "yes"), ("Yeah!", "yes"), ("Correct.", "yes"), ("Okay.", "yes"),
    ("No.", "no"), ("no, that's wrong", "no"), ("Nope.", "no"), ("That's not right.", "no"),
    ("Hmm.", ""), ("Pick up the mug.", ""), ("", ""),
])
def test_answers_to_a_yes_no_question(text, answer):
    assert parse_answer(text) == answer
