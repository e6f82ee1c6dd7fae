"""SpeechRecognizer and CommandInterpreter systems: fixed input ports, forced updates, a diagram."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.language.espeak import espeak_path, synthesize
from graspdiagram.language.asr import Recognizer, Transcript
from graspdiagram.language.audio import AudioClip
from graspdiagram.language.interpret import ConfirmConfig
from graspdiagram.language.speech_system import SPEECH_LATENCY_S, CommandInterpreter, SpeechRecognizer
from graspdiagram.offload import OffloadConfig
from graspdiagram.store import ObjectStore
from graspdiagram.values import LearnedObject


def speechlike(seconds: float = 1.0) -> np.ndarray:
    t = np.arange(int(16000 * seconds)) / 16000
    return (0.3 * np.sin(2 * np.pi * 180 * t) * (np.sin(2 * np.pi * 4 * t) > 0)).astype(np.float32)


@dataclass
class ScriptedRecognizer:
    """Returns a scripted text per clip sequence; counts its calls (to check update logic)."""

    texts: dict
    name: str = "scripted"
    calls: list = field(default_factory=list)

    def transcribe(self, clip, hotwords=()):
        self.calls.append((clip.sequence, list(hotwords)))
        return Transcript(text=self.texts[clip.sequence], seconds=0.01)


def test_scripted_recognizer_is_a_recognizer():
    assert isinstance(ScriptedRecognizer({}), Recognizer)


AT_ONCE = OffloadConfig()  # no latency modelled: a result is visible at the update that asks


def _update(system, context):
    """Runs the system's update now (what a periodic event does in a simulation)."""
    system.ExecuteForcedEvents(context, publish=False)


def test_speech_recognizer_updates_once_per_new_clip():
    fake = ScriptedRecognizer({1: "robot, learn the mug", 2: "pick up the mug"})
    system = SpeechRecognizer(fake, offload=AT_ONCE)
    context = system.CreateDefaultContext()
    audio_port = system.GetInputPort("audio")
    out = system.GetOutputPort("transcript")

    audio_port.FixValue(context, AbstractValue.Make(AudioClip()))  # empty: nothing to hear
    _update(system, context)
    assert out.Eval(context).sequence == -1 and fake.calls == []

    audio_port.FixValue(context, AbstractValue.Make(AudioClip(speechlike(), 16000, sequence=1)))
    system.GetInputPort("hotwords").FixValue(context, AbstractValue.Make(["mug", "toy"]))
    assert out.Eval(context).text == ""  # the output reads state: no work in the output callback
    _update(system, context)
    assert (out.Eval(context).text, out.Eval(context).sequence) == ("robot, learn the mug", 1)
    _update(system, context)  # the same clip again: no second recognition
    assert fake.calls == [(1, ["mug", "toy"])]

    audio_port.FixValue(context, AbstractValue.Make(AudioClip(speechlike(), 16000, sequence=2)))
    _update(system, context)
    assert out.Eval(context).text == "pick up the mug" and len(fake.calls) == 2


def test_speech_recognizer_turns_bad_audio_into_an_error_transcript():
    fake = ScriptedRecognizer({})
    system = SpeechRecognizer(fake, offload=AT_ONCE)
    context = system.CreateDefaultContext()
    system.GetInputPort("audio").FixValue(
        context, AbstractValue.Make(AudioClip(np.zeros(16000, np.float32), 16000, sequence=4)))
    _update(system, context)
    transcript = system.GetOutputPort("transcript").Eval(context)
    assert transcript.sequence == 4 and transcript.text == "" and "silent" in transcript.error
    assert fake.calls == []


def test_no_direct_feedthrough():
    system = SpeechRecognizer(ScriptedRecognizer({}))
    assert not system.HasAnyDirectFeedthrough()
    interpreter = CommandInterpreter(lambda: ([], np.zeros((0, 0), np.float32)))
    assert not interpreter.HasAnyDirectFeedthrough()


def _learned(name: str) -> LearnedObject:
    from graspdiagram.language.semantic import default_encoder

    encoder = default_encoder()
    return LearnedObject(name=name, name_embedding=encoder.encode_one(name), image_rgb=np.zeros((4, 4, 3), np.uint8),
                         mask=np.ones((4, 4), bool), principal_axis=0.0, embedding_model=encoder.model_id)


@pytest.fixture
def store(tmp_path):
    from graspdiagram.language.semantic import default_encoder

    encoder = default_encoder()
    with ObjectStore(tmp_path / "objects.db") as s:
        for name in ("screwdriver", "toy", "spoon"):
            s.add_object(LearnedObject(name=name, name_embedding=encoder.encode_one(name),
                                       image_rgb=np.zeros((4, 4, 3), np.uint8), mask=np.ones((4, 4), bool),
                                       principal_axis=0.0, embedding_model=encoder.model_id))
        yield s


def test_command_interpreter_matches_against_the_store(store):
    system = CommandInterpreter(store.name_embeddings)
    context = system.CreateDefaultContext()
    port = system.GetInputPort("transcript")
    command = system.GetOutputPort("command")
    assert system.GetOutputPort("known_names").Eval(context) == ["screwdriver", "toy", "spoon"]

    port.FixValue(context, AbstractValue.Make(Transcript("Could you pick up the toy?", sequence=1)))
    _update(system, context)
    got = command.Eval(context)
    assert (got.intent, got.object, got.match, got.ok, got.sequence) == ("pick", "toy", "toy", True, 1)

    port.FixValue(context, AbstractValue.Make(Transcript("please pick up the laptop", sequence=2)))
    _update(system, context)
    got = command.Eval(context)
    assert not got.ok and got.match is None and "unknown object 'laptop'" in got.message

    # An object learned while the diagram runs is known at the next transcript.
    from graspdiagram.language.semantic import default_encoder

    store.add_object(LearnedObject(name="laptop", name_embedding=default_encoder().encode_one("laptop"),
                                   image_rgb=np.zeros((4, 4, 3), np.uint8), mask=np.ones((4, 4), bool),
                                   principal_axis=0.0, embedding_model="all-MiniLM-L6-v2"))
    port.FixValue(context, AbstractValue.Make(Transcript("please pick up the laptop", sequence=3)))
    _update(system, context)
    assert command.Eval(context).match == "laptop"
    assert "laptop" in system.GetOutputPort("known_names").Eval(context)

    port.FixValue(context, AbstractValue.Make(Transcript(sequence=4, error="clip is silent")))
    _update(system, context)
    got = command.Eval(context)
    assert (got.intent, got.ok, got.message, got.sequence) == ("unknown", False, "clip is silent", 4)


def test_diagram_with_the_hotwords_loop_simulates(store):
    fake = ScriptedRecognizer({1: "robot, learn the stapler", 2: "grab the spoon please"})
    builder = DiagramBuilder()
    speech = builder.AddSystem(SpeechRecognizer(fake))
    interpreter = builder.AddSystem(CommandInterpreter(store.name_embeddings))
    builder.Connect(speech.GetOutputPort("transcript"), interpreter.GetInputPort("transcript"))
    builder.Connect(interpreter.GetOutputPort("known_names"), speech.GetInputPort("hotwords"))
    builder.ExportInput(speech.GetInputPort("audio"), "audio")
    builder.ExportOutput(interpreter.GetOutputPort("command"), "command")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("audio").FixValue(context, AbstractValue.Make(AudioClip(speechlike(), 16000, sequence=1)))
    # the transcript comes out the modelled latency after the clip, whatever the machine's speed
    simulator.AdvanceTo(SPEECH_LATENCY_S - 0.05)
    assert diagram.GetOutputPort("command").Eval(context).sequence == -1
    simulator.AdvanceTo(SPEECH_LATENCY_S + 0.1)
    got = diagram.GetOutputPort("command").Eval(context)
    assert (got.intent, got.object, got.sequence) == ("learn", "stapler", 1)
    diagram.GetInputPort("audio").FixValue(context, AbstractValue.Make(AudioClip(speechlike(), 16000, sequence=2)))
    simulator.AdvanceTo(2 * SPEECH_LATENCY_S + 0.3)
    got = diagram.GetOutputPort("command").Eval(context)
    assert (got.intent, got.match, got.sequence) == ("pick", "spoon", 2)
    assert fake.calls[-1][1] == ["screwdriver", "toy", "spoon"]  # the store's names reached the recognizer
    assert len(fake.calls) == 2


@pytest.mark.skipif(espeak_path() is None, reason="espeak-ng is not installed (apt-get install espeak-ng)")
def test_real_whisper_in_the_diagram(store):
    from graspdiagram.language.rescore import CommandRecognizer

    builder = DiagramBuilder()
    speech = builder.AddSystem(SpeechRecognizer(CommandRecognizer()))
    interpreter = builder.AddSystem(CommandInterpreter(store.name_embeddings))
    builder.Connect(speech.GetOutputPort("transcript"), interpreter.GetInputPort("transcript"))
    builder.Connect(interpreter.GetOutputPort("known_names"), speech.GetInputPort("hotwords"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    clip = synthesize("please robot, pick up the screwdriver", "en-us", 160)
    speech.GetInputPort("audio").FixValue(speech.GetMyContextFromRoot(context),
                                          AbstractValue.Make(AudioClip(clip.samples, clip.rate, sequence=1)))
    simulator.AdvanceTo(SPEECH_LATENCY_S + 0.1)
    got = interpreter.GetOutputPort("command").Eval(interpreter.GetMyContextFromRoot(context))
    assert (got.intent, got.match, got.ok) == ("pick", "screwdriver", True), got


def test_an_ambiguous_rescored_transcript_is_asked_about_and_the_answer_decides(store):
    """Two stored names the recognizer cannot tell apart: the robot asks which, and the next
    transcript answers with the name alone; nothing moves before the answer."""
    system = CommandInterpreter(store.name_embeddings, confirm=ConfirmConfig(ambiguous=True))
    context = system.CreateDefaultContext()
    port = system.GetInputPort("transcript")

    def say(sequence, text, **fields):
        port.FixValue(context, AbstractValue.Make(Transcript(text, sequence=sequence, **fields)))
        _update(system, context)
        return system.GetOutputPort("command").Eval(context)

    got = say(1, "Pick up the spoon.", rescored=True, ambiguous=("spoon", "toy"))
    assert (got.intent, got.confirms, got.match, got.ok, got.options) == ("confirm", "pick", None, False,
                                                                         ("spoon", "toy"))
    assert got.message == "which one: the spoon or the toy?" and got.turn == 1
    got = say(2, "Yes, please.")  # a yes does not say which
    assert got.intent == "confirm" and got.message.startswith("please say the name") and got.turn == 2
    got = say(3, "The spoon.")
    assert (got.intent, got.match, got.ok, got.sequence) == ("pick", "spoon", True, 3)
    # "no" drops it; an unclear answer asks again; a new command replaces the question
    say(4, "Pick up the spoon.", rescored=True, ambiguous=("spoon", "toy"))
    got = say(5, "No, that's wrong.")
    assert (got.intent, got.ok, got.match) == ("unknown", False, None) and "nothing done" in got.message
    say(6, "Pick up the spoon.", rescored=True, ambiguous=("spoon", "toy"))
    got = say(7, "Hmm.")
    assert got.intent == "confirm" and got.message.startswith("please say the name")
    got = say(8, "Grab the screwdriver.")
    assert (got.intent, got.match, got.ok) == ("pick", "screwdriver", True)


def test_a_learned_names_pronunciation_is_recorded_and_found_by_sound(store):
    """A learn keeps its name as heard with a pronunciation key: once the store has the name,
    the interpreter records the key there, and a later request spelt otherwise finds it."""
    from graspdiagram.language.pronounce import key_variants, phonemes

    system = CommandInterpreter(store.name_embeddings, confirm=ConfirmConfig())
    context = system.CreateDefaultContext()
    port = system.GetInputPort("transcript")

    def say(sequence, text, **fields):
        port.FixValue(context, AbstractValue.Make(Transcript(text, sequence=sequence, **fields)))
        _update(system, context)
        return system.GetOutputPort("command").Eval(context)

    got = say(1, "Robot, learn the metro gnome.", rescored=True, object_kind="heard", margin=4.0,
              intent="learn", object="metro gnome", readings=("metronome",))
    assert (got.intent, got.object, got.message) == ("confirm", "metro gnome", "did you say 'metro gnome'? (yes / no)")
    got = say(2, "Yes.")
    assert (got.intent, got.object, got.ok, got.readings) == ("learn", "metro gnome", True, ("metronome",))
    store.add_object(_learned("metro gnome"))  # what the registrar stores for the learn
    _update(system, context)
    key = store.pronunciations()["metro gnome"]
    assert key_variants(key) == [phonemes("metro gnome"), phonemes("metronome")]
    got = say(3, "Bring me the metronome.", rescored=True)
    assert (got.intent, got.match, got.ok) == ("pick", "metro gnome", True) and got.sound >= 0.75


def test_an_ambiguous_rescored_transcript_moves_nothing_without_confirmation(store):
    """With confirmation off, an ambiguous transcript is refused with both names, rather than
    picking either."""
    system = CommandInterpreter(store.name_embeddings, confirm=None)
    context = system.CreateDefaultContext()
    port = system.GetInputPort("transcript")
    port.FixValue(context, AbstractValue.Make(Transcript("Pick up the spoon.", sequence=1, rescored=True,
                                                         ambiguous=("spoon", "toy"))))
    _update(system, context)
    got = system.GetOutputPort("command").Eval(context)
    assert (got.intent, got.object, got.ok, got.match) == ("pick", "spoon", False, None)
    assert "'spoon' or 'toy'" in got.message
    # A rescored transcript is final: its runners-up are not tried.
    port.FixValue(context, AbstractValue.Make(Transcript("Pick up the laptop.", sequence=2, rescored=True,
                                                         alternatives=("Pick up the toy.",))))
    _update(system, context)
    got = system.GetOutputPort("command").Eval(context)
    assert not got.ok and got.match is None and "unknown object 'laptop'" in got.message
