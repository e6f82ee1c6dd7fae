"""The shipped spoken requests (models/voice): coverage, format, the seeded rule, regeneration,
errors, and Whisper hearing them as the right commands."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import soundfile

from graspdiagram.language.espeak import espeak_path, synthesize
from graspdiagram.cli import main
from graspdiagram.errors import ModelFileError
from graspdiagram.language.audio import AudioClip, check_speech
from graspdiagram.language.intent import LEARN, PICK, parse_command
from graspdiagram.language.interpret import interpret_transcript
from graspdiagram.language.voice_clips import (
    MANIFEST, REGENERATE, ClipConfig, catalogue_voices, load_manifest, plan_clips, render_clip, spoken_name,
    trim_silence, write_clips,
)
from graspdiagram.station.objects import object_names

needs_espeak = pytest.mark.skipif(espeak_path() is None,
                                  reason="espeak-ng is not installed (make system-deps); the shipped clips need "
                                         "nothing, regenerating them needs it")


@pytest.fixture(scope="module")
def manifest():
    return load_manifest()


def test_every_shipped_object_has_learn_and_pick_clips_that_parse_as_the_request(manifest):
    assert manifest.objects == object_names()
    assert len(manifest.all_clips) >= 2 * len(object_names())
    for name in object_names():
        for intent in (LEARN, PICK):
            clips = manifest.clips(intent, name)
            assert len(clips) == manifest.config.clips_per_request
            assert len({c.text for c in clips}) == len(clips) and len({c.voice for c in clips}) == len(clips)
            for clip in clips:
                command = parse_command(clip.text)
                assert (clip.intent, clip.object, clip.name) == (intent, name, spoken_name(name, manifest.config))
                assert (command.intent, command.object) == (intent, clip.name), clip.text


def test_the_manifest_is_the_seeded_rule(manifest):
    """The texts, voices and speeds are what plan_clips draws for the manifest's settings, and
    one object's clips do not depend on the others made."""
    planned = plan_clips(manifest.objects, manifest.config)
    shipped = [(c.intent, c.object, c.text, c.voice, c.wpm, c.file) for c in manifest.all_clips]
    assert sorted((c.intent, c.object, c.text, c.voice, c.wpm, c.file) for c in planned) == sorted(shipped)
    assert plan_clips(["mug"], manifest.config) == [c for c in planned if c.object == "mug"]
    assert {c.voice for c in manifest.all_clips} == set(catalogue_voices(manifest.config)) | \
        set(catalogue_voices(manifest.config, held_out=True))
    other = plan_clips(manifest.objects, ClipConfig(seed=manifest.config.seed + 1))
    assert [c.text for c in other] != [c.text for c in planned] or \
        [c.voice for c in other] != [c.voice for c in planned]


def test_clips_load_as_16khz_speech_and_the_folder_stays_small(manifest):
    total = 0
    for clip in manifest.all_clips:
        path = manifest.folder / clip.file
        info = soundfile.info(str(path))
        assert (info.samplerate, info.channels, info.subtype) == (16000, 1, "PCM_16"), clip.file
        audio = manifest.load(clip, sequence=7)
        assert isinstance(audio, AudioClip) and audio.rate == 16000 and audio.sequence == 7
        assert abs(audio.seconds - clip.seconds) < 1e-3 and 0.8 < audio.seconds < 4.5
        check_speech(audio.samples, audio.rate, clip.file)  # raises on silence or a steady sound
        edge = int(0.02 * audio.rate)  # trimmed: quiet at both ends, speech in between
        assert np.abs(audio.samples[:edge]).max() < 0.5 * np.abs(audio.samples).max()
        total += path.stat().st_size
    for clip in manifest.answer_clips:  # "yes" and the names said alone, slowly
        audio = manifest.load(clip)
        assert 0.3 < audio.seconds < 3.0 and clip.wpm == manifest.config.answer_wpm, clip.file
        total += (manifest.folder / clip.file).stat().st_size
    assert total < 1.2e7


@needs_espeak
def test_regenerating_a_clip_gives_the_same_speech(manifest):
    for clip in (manifest.clips(PICK, "mug")[0], manifest.clips(LEARN, "clothes_peg")[1]):
        again = render_clip(clip, manifest.config, synthesize)
        tolerance = max(0.15, 0.1 * clip.seconds)  # another espeak-ng version may speak a little differently
        assert abs(again.seconds - clip.seconds) < tolerance, (clip.file, again.seconds, clip.seconds)
        if manifest.made_with.split(":")[-1].strip() in _espeak_version():
            shipped = manifest.load(clip).samples
            assert len(again.samples) == len(shipped)
            assert np.abs(again.samples - shipped).max() < 2 / 32768  # the same samples, to 16-bit rounding


def _espeak_version() -> str:
    import subprocess

    return subprocess.run([espeak_path(), "--version"], capture_output=True, text=True).stdout


def test_every_voice_has_a_yes_and_every_request_voice_says_the_name_alone(manifest):
    config = manifest.config
    voices = set(catalogue_voices(config)) | set(catalogue_voices(config, held_out=True))
    assert {c.voice for c in manifest.answers[""]} == voices and {c.text for c in manifest.answers[""]} == {"yes"}
    for name in object_names():
        for intent in (LEARN, PICK):
            for clip in manifest.clips(intent, name):
                answer = manifest.answer_clip(clip.name, clip.voice, name)
                assert answer is not None and answer.text == clip.name, (name, clip.voice)
                assert manifest.answer_clip("yes", clip.voice, name).text == "yes"
    assert manifest.answer_clip("kazoo", "en-us+f3", "mug") is None


def test_the_evaluation_objects_speak_held_out_language(manifest):
    """The imitation eval's objects: names, phrasings and voices of their own (heldout.json),
    none of which a development object's clip uses."""
    from graspdiagram.bench.sets import GRASP_DEV_OBJECTS, GRASP_EVAL_OBJECTS

    held = manifest.config.heldout
    assert held is not None and set(held.objects) == set(GRASP_EVAL_OBJECTS)
    dev = [c for c in manifest.all_clips if c.object in GRASP_DEV_OBJECTS]
    ev = [c for c in manifest.all_clips if c.object in GRASP_EVAL_OBJECTS]
    assert len(ev) == 4 * len(GRASP_EVAL_OBJECTS) and dev
    assert not {c.voice for c in ev} & {c.voice for c in dev}
    phrasing = lambda c: c.text.replace(c.name, "{}")  # noqa: E731
    assert not {phrasing(c) for c in ev} & {phrasing(c) for c in dev}
    assert {phrasing(c) for c in ev} <= set(held.learn_phrasings + held.pick_phrasings)
    assert all(c.name == held.name(c.object) != spoken_name(c.object) for c in ev)


# ---- errors ------------------------------------------------------------------------------------


def _copy(manifest, tmp_path):
    folder = tmp_path / "voice"
    shutil.copytree(manifest.folder, folder)
    return folder


def test_a_missing_or_damaged_manifest_names_the_regenerate_command(tmp_path, manifest):
    with pytest.raises(ModelFileError) as err:
        load_manifest(tmp_path)
    assert "missing" in err.value.problem and REGENERATE in err.value.fix
    folder = _copy(manifest, tmp_path)
    (folder / MANIFEST).write_text((folder / MANIFEST).read_text()[:200])
    with pytest.raises(ModelFileError) as err:
        load_manifest(folder)
    assert "damaged" in err.value.problem and REGENERATE in err.value.fix
    data = json.loads((manifest.folder / MANIFEST).read_text())
    del data["requests"]
    (folder / MANIFEST).write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match="damaged"):
        load_manifest(folder)


def test_a_missing_or_altered_clip_names_the_regenerate_command(tmp_path, manifest):
    folder = _copy(manifest, tmp_path)
    copy = load_manifest(folder)
    missing, altered = copy.clips(PICK, "mug")
    (folder / missing.file).unlink()
    with pytest.raises(ModelFileError) as err:
        copy.load(missing)
    assert "missing" in err.value.problem and REGENERATE in err.value.fix
    data = bytearray((folder / altered.file).read_bytes())
    middle = len(data) // 2
    data[middle:middle + 100] = b"\x7f" * 100
    (folder / altered.file).write_bytes(bytes(data))
    with pytest.raises(ModelFileError) as err:
        copy.load(altered)
    assert "damaged" in err.value.problem and REGENERATE in err.value.fix
    with pytest.raises(Exception, match="no spoken 'pick' clip for object 'teapot'") as err:
        copy.clips(PICK, "teapot")
    assert "--objects teapot" in err.value.fix


# ---- writing a folder (a stand-in synthesiser: no espeak-ng needed) -----------------------------


def _tone(text: str, voice: str, wpm: int, *, pitch: int) -> AudioClip:
    """0.5 s of silence, a warbling tone as long as the text, 0.5 s of silence."""
    rate = 16000
    t = np.arange(int(rate * 0.05 * len(text))) / rate
    speech = 0.3 * np.sin(2 * np.pi * (120 + pitch + len(voice)) * t) * (np.sin(2 * np.pi * 3 * t) > -0.5)
    silence = np.zeros(rate // 2)
    return AudioClip(np.concatenate([silence, speech, silence]).astype(np.float32), rate)


def test_trimming_keeps_the_speech_and_a_little_silence():
    clip = _tone("robot, pick up the mug", "en-us", 150, pitch=50)
    trimmed = trim_silence(clip, below_peak_db=40.0, pad_s=0.1)
    speech_s = 0.05 * len("robot, pick up the mug")
    assert abs(trimmed.seconds - (speech_s + 0.2)) < 0.07
    assert trimmed.seconds < clip.seconds - 0.7


def test_writing_a_few_objects_keeps_the_others_and_never_mixes_two_rules(tmp_path):
    out = tmp_path / "voice"
    config = ClipConfig(seed=3)
    first = write_clips(out, ["mug", "spoon"], config, _tone, "tone 1.0")
    assert first.objects == ["mug", "spoon"] and len(list(out.glob("[lp]*/*.wav"))) == 8
    assert {c.object for c in first.answer_clips} == {"", "mug", "spoon"}
    mug_file = out / first.clips(PICK, "mug")[0].file
    (out / "pick" / "old_0.wav").write_bytes(b"stale")
    again = write_clips(out, ["spoon", "banana"], config, _tone, "tone 1.0")
    assert load_manifest(out).objects == ["banana", "mug", "spoon"] == again.objects
    assert mug_file.is_file() and not (out / "pick" / "old_0.wav").exists()
    readme = (out / "README.md").read_text()
    assert f"{REGENERATE} --seed 3" in readme and "tone 1.0" in readme
    for clip in again.all_clips + again.answer_clips:
        assert load_manifest(out).load(clip).rate == 16000
    assert {c.object for c in again.answer_clips} == {"", "banana", "mug", "spoon"}
    with pytest.raises(Exception, match="other settings") as err:
        write_clips(out, ["mug"], ClipConfig(seed=4), _tone, "tone 1.0")
    assert "leave out --objects" in err.value.fix
    replaced = write_clips(out, ["banana", "mug", "spoon"], ClipConfig(seed=4), _tone, "tone 1.0")
    assert replaced.config.seed == 4 == load_manifest(out).config.seed


def test_the_command_says_when_espeak_is_missing_and_refuses_unknown_objects(tmp_path, monkeypatch, capsys):
    import graspdiagram.language.espeak as espeak

    monkeypatch.setattr(espeak, "espeak_path", lambda: None)
    assert main(["voice", "clips", "--out", str(tmp_path / "v")]) == 2
    err = capsys.readouterr().err
    assert "espeak-ng is not installed" in err and "make system-deps" in err
    monkeypatch.undo()
    if espeak_path() is not None:
        assert main(["voice", "clips", "--out", str(tmp_path / "v"), "--objects", "teapot"]) == 2
        assert "unknown object 'teapot'" in capsys.readouterr().err
    assert not (tmp_path / "v").exists()


@needs_espeak
def test_the_command_makes_one_object_as_shipped(tmp_path, manifest):
    out = tmp_path / "v"
    assert main(["voice", "clips", "--out", str(out), "--objects", "mug",
                 "--seed", str(manifest.config.seed)]) == 0
    made = load_manifest(out)
    assert made.objects == ["mug"]
    for intent in (LEARN, PICK):
        assert [(c.text, c.voice, c.wpm) for c in made.clips(intent, "mug")] == \
            [(c.text, c.voice, c.wpm) for c in manifest.clips(intent, "mug")]


# ---- Whisper hears them -------------------------------------------------------------------------


def test_whisper_hears_three_shipped_clips_as_the_right_commands(manifest):
    """Two picks act at once; a learn acts at once when its name is new, and is confirmed first
    when the store already holds the name (ConfirmConfig.known_learns: teaching a name again is
    rare, a mishearing is not), the person's shipped "yes" then carrying it out."""
    from graspdiagram.language.interpret import CONFIRM, interpret_answer
    from graspdiagram.language.rescore import CommandRecognizer
    from graspdiagram.language.semantic import default_encoder

    recognizer = CommandRecognizer()
    encoder = default_encoder()
    everything = sorted({c.name for c in manifest.all_clips})  # the store after every object was learned
    for intent, card, k in ((PICK, "mug", 0), (PICK, "marker_blue", 1), (LEARN, "toy_car", 0)):
        clip = manifest.clips(intent, card)[k]
        stores = [everything] if intent == PICK else [[n for n in everything if n != clip.name], everything]
        for names in stores:
            embeddings = encoder.encode(names)
            transcript = recognizer.transcribe(manifest.load(clip), hotwords=names)
            got = interpret_transcript(transcript, names, embeddings, encoder=encoder)
            if intent == LEARN and clip.name in names:  # taught again: asked about, then "yes"
                assert (got.intent, got.confirms, got.ok) == (CONFIRM, LEARN, False), (clip.text, transcript.text, got)
                assert got.object.replace("-", " ") == clip.name and clip.name in got.message, got
                yes = manifest.answer_clip("yes", clip.voice, card)
                answer = recognizer.transcribe(manifest.load(yes), hotwords=names)
                got = interpret_answer(got, answer, names, embeddings, encoder=encoder)
            assert got.ok and got.intent == intent, (clip.text, transcript.text, got)
            if intent == PICK:
                assert got.match == clip.name, (clip.text, transcript.text, got)
            else:
                assert got.object.replace("-", " ") == clip.name, (clip.text, transcript.text, got)
