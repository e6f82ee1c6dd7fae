"""The imitation diagram end to end: built once, the simulated person teaches by voice (a shipped
espeak-ng clip through Whisper) and demonstration, then asks for the object by voice in clutter;
the robot lifts it. Plus the refusals that cross the whole diagram."""

import numpy as np
import pytest

from graspdiagram.harness.imitation_session import SessionConfig
from graspdiagram.harness.imitation_setup import simulated_imitation
from graspdiagram.harness.scenarios import tabletop_scenario
from graspdiagram.imitation.diagram import ImitationConfig, Voice
from graspdiagram.imitation.models import load_models
from graspdiagram.imitation.supervisor import SupervisorConfig
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.hand import PinchTarget
from graspdiagram.language.audio import AudioClip
from graspdiagram.language.names import name_key
from graspdiagram.simulated.voice import PersonVoice, VoiceMode, person_voice
from graspdiagram.station import ports
from graspdiagram.store import ObjectStore


def _session(tmp_path, voice: str, objects=("mug", "small_box"), supervisor=SupervisorConfig(),
             session=SessionConfig()):
    scenario = tabletop_scenario(Scenario(arm="gen3"), list(objects))
    models = load_models(ObjectStore(tmp_path / "objects.db"), audio=voice != "text")
    config = ImitationConfig(voice=Voice.TEXT if voice == "text" else Voice.AUDIO, supervisor=supervisor)
    sim = simulated_imitation(scenario, models, person_voice(VoiceMode(voice)), config, session=session)
    return sim.built, sim.person, sim.session, models.store


@pytest.mark.slow
def test_learn_by_voice_then_pick_in_clutter_lifts_the_object(tmp_path):
    built, person, session, store = _session(tmp_path, "clips")
    rng = np.random.default_rng(3)
    session.arrange(person.teach_layout("mug", rng))
    learned = session.learn("mug")
    assert learned.success, learned.message
    # stored as heard ("mug" or "mugs": the same name, as the judge's learn check reads it)
    assert [name_key(n) for n in store.object_names()] == [name_key("mug")]
    assert [s["step"] for s in learned.steps] == ["observe", "object image", "wait for grasp", "grasp image",
                                                 "register"]
    session.arrange(person.clutter_layout(["small_box", "mug"], rng))
    picked = session.pick("mug")
    assert picked.success, (picked.result, picked.message)
    assert picked.picked == "mug" and picked.grip_error_cm < 1.5
    assert "mug" in picked.heard
    assert session.output("state") == "idle"  # let go and back to idle
    mug_z = built.station.object_pose(built.station.GetMyContextFromRoot(session.root), "mug").translation()[2]
    assert mug_z < 0.03  # put back down
    # The same diagram goes on: an unknown name is refused with the known names, nothing moves.
    before = built.station.GetOutputPort(ports.EE_POSE).Eval(built.station.GetMyContextFromRoot(session.root))
    banana = person.voice.manifest.clips("pick", "banana")[0]  # a name the robot never learned
    row = session.say(person.voice.manifest.load(banana), source=banana.file)
    assert row.result == "refused" and "known objects: mug" in row.message
    after = built.station.GetOutputPort(ports.EE_POSE).Eval(built.station.GetMyContextFromRoot(session.root))
    assert np.linalg.norm(after.translation() - before.translation()) < 0.005


def test_a_learn_with_no_hand_shown_is_refused_and_nothing_stored(tmp_path, monkeypatch):
    built, person, session, store = _session(tmp_path, "text", objects=("small_box",),
                                             supervisor=SupervisorConfig(grasp_timeout_s=2.0),
                                             session=SessionConfig(attempts=1))
    session.arrange(person.teach_layout("small_box", np.random.default_rng(0)))
    nowhere = PinchTarget(np.zeros(3), np.zeros(3), np.array([0.0, 0.0, -1.0]))
    monkeypatch.setattr(person, "pinch", lambda *a, **k: (None, nowhere))  # never shows the grasp
    row = session.learn("small_box")
    assert row.result == "refused" and "no hand seen" in row.message
    assert store.object_names() == []


@pytest.mark.slow
def test_an_object_model_without_a_card_is_pinched_where_the_camera_sees_it_and_learned(tmp_path, monkeypatch):
    # pybullet's random objects carry no reference grasp: the person plans the pinch from the
    # depth points it sees, which must not include the robot's own fingers in the view
    from graspdiagram.simulated.scenes import random_urdf_paths, renderable_random_urdf

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    model = renderable_random_urdf(random_urdf_paths([206])[0])
    built, person, session, store = _session(tmp_path, "text", objects=(model,), session=SessionConfig(attempts=1))
    (instance,) = built.station.objects
    session.arrange(person.teach_layout(instance, np.random.default_rng(1)))
    row = session.learn(instance)
    assert row.success, row.message
    X_WO = built.station.object_pose(built.station.GetMyContextFromRoot(session.root), instance)
    pinch_O = session.demonstrated[instance].centre_O  # the pinch centre in the object's frame
    assert np.linalg.norm(pinch_O[:2]) < 0.06 and (X_WO.multiply(pinch_O))[2] < 0.08


class _HeardAsSaid:
    """A recognizer that hears each clip as the words it was made from (its `source`), sure of
    every name but 'metronome', a name in no list (the robot asks "did you say ...?")."""

    def transcribe(self, clip, hotwords=()):
        from graspdiagram.language.asr import HEARD, KNOWN, Transcript

        return Transcript(text=clip.source, rescored=True,
                          object_kind=HEARD if "metronome" in clip.source else KNOWN)


class _SpokenAsText(PersonVoice):
    """The person's words as a clip that carries them in `source` (speech with rises and falls)."""

    def __init__(self, renames=None):
        super().__init__(VoiceMode.TEXT)
        self.renames = dict(renames or {})

    def request(self, intent, card_name, attempt=0):
        return self._clip(super().request(intent, card_name, attempt))

    def answer(self, question, card_name, turn=1, meant=None):
        return self._clip(super().answer(question, card_name, turn, meant))

    def _clip(self, text: str) -> AudioClip:
        for name, said in self.renames.items():
            text = text.replace(name, said)
        rng = np.random.default_rng(len(text))
        samples = np.concatenate([np.zeros(4000), 0.3 * rng.standard_normal(12000), np.zeros(4000)]).astype(np.float32)
        return AudioClip(samples, 16000, source=text)


@pytest.mark.slow
def test_a_question_left_unanswered_does_not_make_the_next_request_said_twice(tmp_path):
    # The robot asks "did you say 'metronome'?", the person answers with the name again (heard
    # as 'metronome' each time) until the session gives up; the question is still held when the
    # next row asks for the box. That row is said once, carried out once,
    # and the row after it acts on its own request (the rows never fall out of step).
    scenario = tabletop_scenario(Scenario(arm="gen3"), ["small_box", "mug"])
    models = load_models(ObjectStore(tmp_path / "objects.db"), audio=False)
    models.recognizer = _HeardAsSaid()
    sim = simulated_imitation(scenario, models, _SpokenAsText({"mug": "metronome"}), ImitationConfig(voice=Voice.AUDIO))
    session, person, rng = sim.session, sim.person, np.random.default_rng(4)
    session.arrange(person.teach_layout("small_box", rng))
    assert session.learn("small_box").success
    session.arrange(person.teach_layout("mug", rng))
    unanswered = session.learn("mug")
    assert unanswered.result == "failed" and unanswered.turns >= 2 and "metronome" in unanswered.message, unanswered
    assert session.output("interpretation").intent == "confirm"  # the question is still held
    rows = []
    for _ in range(2):
        session.arrange(person.clutter_layout(["small_box"], rng))
        rows.append(session.pick("small_box"))
    # the first, said where an answer was expected, is asked about once ("did you mean ...?",
    # interpret.ConfirmConfig.commands_in_answers); the second is carried out at once
    for row, turns in zip(rows, (1, 0)):
        assert row.harness_error == "" and row.attempts == 1 and row.turns == turns, row.as_dict()
        assert row.success and row.acted_on == "pick small box" and row.notes == [], row.as_dict()
    supervisor = sim.built.supervisor
    assert supervisor.state(supervisor.GetMyContextFromRoot(session.root)).queue == ()


TALL_BOTTLE_SDF = """<?xml version="1.0"?>
<sdf version="1.7"><model name="tall_bottle"><link name="body">
  <inertial><pose>0 0 0.14 0 0 0</pose><mass>0.3</mass>
    <inertia><ixx>0.002</ixx><iyy>0.002</iyy><izz>0.00005</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>
  <visual name="v"><pose>0 0 0.14 0 0 0</pose><geometry><cylinder><radius>0.018</radius><length>0.28</length></cylinder>
    </geometry><material><diffuse>0.2 0.5 0.8 1</diffuse></material></visual>
  <collision name="c"><pose>0 0 0.14 0 0 0</pose><geometry><cylinder><radius>0.018</radius><length>0.28</length>
    </cylinder></geometry></collision>
</link></model></sdf>
"""


@pytest.mark.slow
def test_the_person_shows_a_pinch_in_view_on_a_tall_narrow_model_without_a_card(tmp_path):
    # its top comes within the gripper's reach of the camera, and a pinch near it puts the hand
    # out of view: the person sees the object (its true bounding box, not the robot's depth
    # cut) and pinches lower, from a side where the wrist camera sees the whole hand
    model = tmp_path / "tall_bottle" / "tall_bottle.sdf"
    model.parent.mkdir()
    model.write_text(TALL_BOTTLE_SDF)
    built, person, session, store = _session(tmp_path, "text", objects=(str(model),), session=SessionConfig(attempts=1))
    (instance,) = built.station.objects
    session.arrange(person.teach_layout(instance, np.random.default_rng(0)))
    row = session.learn(instance)
    assert row.harness_error == "", row.harness_error  # the hand was in view
    assert row.success, row.message
    pinch = session.demonstrated[instance]
    assert 0.05 < pinch.centre_O[2] < 0.23  # below the top, on the bottle
