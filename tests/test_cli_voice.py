"""`graspdiagram hear` and `graspdiagram objects ...` through the real CLI entry point."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from graspdiagram.language.espeak import espeak_path
from graspdiagram.cli import main
from graspdiagram.store import ObjectStore
from graspdiagram.values import Demonstration, LearnedObject

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def encoder():
    from graspdiagram.language.semantic import default_encoder

    return default_encoder()


@pytest.fixture
def store_path(tmp_path, encoder) -> Path:
    path = tmp_path / "objects.db"
    with ObjectStore(path) as store:
        for i, name in enumerate(("screwdriver", "toy", "spoon")):
            store.add_object(LearnedObject(
                name=name, name_embedding=encoder.encode_one(name),
                image_rgb=np.full((6, 8, 3), 40 * i, np.uint8), mask=np.eye(6, 8, dtype=bool),
                principal_axis=0.1 * i, learned_at=1.7e9 + i, embedding_model=encoder.model_id))
        store.add_demonstration(Demonstration(
            object_name="toy", arm="panda", X_WHover=np.eye(4), X_WGrasp=np.eye(4), gripper_width=0.03,
            gripper_force=20.0, hover_rgb=np.zeros((4, 4, 3), np.uint8)))
    return path


def test_help_is_fast_and_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "graspdiagram.cli", "--help"], capture_output=True, text=True,
                         cwd=REPO, timeout=60)
    assert out.returncode == 0 and "hear" in out.stdout and "objects" in out.stdout
    probe = ("import sys, graspdiagram.cli as c; c.build_parser(); "
             "print(sorted(m for m in ('faster_whisper', 'torch', 'sentence_transformers', 'pydrake') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert loaded.stdout.strip() == "[]", loaded.stderr


@pytest.mark.skipif(espeak_path() is None, reason="espeak-ng is not installed (apt-get install espeak-ng)")
def test_hear_json_against_a_store(tmp_path, store_path, capsys):
    wav = tmp_path / "command.wav"
    subprocess.run([espeak_path(), "-v", "en-us", "-s", "160", "-w", str(wav),
                    "please robot, pick up the screwdriver"], check=True)
    assert main(["hear", str(wav), "--json", "-", "--store", str(store_path)]) == 0
    report = json.loads(capsys.readouterr().out)  # stdout holds the JSON alone
    assert {"text", "intent", "object", "match", "similarity", "heard", "rescored"} <= set(report)
    assert report["rescored"] is True
    assert (report["intent"], report["object"], report["match"]) == ("pick", "screwdriver", "screwdriver")
    assert report["similarity"] > 0.9 and report["ok"] is True
    assert report["window_s"] == 10.0  # a sure command needs no second pass

    assert main(["hear", str(wav), "--store", str(store_path)]) == 0  # the human-readable form
    text = capsys.readouterr().out
    assert "intent:     pick" in text and "match:      screwdriver (similarity" in text

    unknown = tmp_path / "unknown.wav"
    subprocess.run([espeak_path(), "-v", "en-us", "-s", "160", "-w", str(unknown),
                    "could you pick up the laptop?"], check=True)
    assert main(["hear", str(unknown), "--json", str(tmp_path / "unknown.json"), "--store", str(store_path)]) == 0
    report = json.loads((tmp_path / "unknown.json").read_text())
    assert f"wrote {tmp_path / 'unknown.json'}" in capsys.readouterr().out  # with the summary lines
    assert report["intent"] == "pick" and report["match"] is None and report["ok"] is False
    assert report["window_s"] == 30.0  # an unknown name is heard again in the full window
    # --first-window 0: one pass, in the full window, even for a sure command
    assert main(["hear", str(wav), "--json", "-", "--store", str(store_path), "--first-window", "0"]) == 0
    assert json.loads(capsys.readouterr().out)["window_s"] == 30.0
    assert "known objects: screwdriver, toy, spoon" in report["message"]


def test_hear_bad_audio_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.wav"
    bad.write_text("not audio")
    assert main(["hear", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "not an audio file" in err and "fix:" in err
    assert main(["hear"]) == 2
    assert "either an audio FILE or --mic" in capsys.readouterr().err
    assert main(["hear", str(tmp_path / "x.wav"), "--model", str(tmp_path)]) == 2


def test_objects_list_show(store_path, tmp_path, capsys):
    assert main(["objects", "list", "--store", str(store_path)]) == 0
    out = capsys.readouterr().out
    assert "3 object(s)" in out and "screwdriver" in out and "demos 1" in out
    assert main(["objects", "list", "--json", "-", "--store", str(store_path)]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert [o["name"] for o in listing["objects"]] == ["screwdriver", "toy", "spoon"]
    assert listing["objects"][1]["demonstrations"] == 1 and listing["objects"][0]["embedding_dim"] == 384

    assert main(["objects", "show", "toy", "--json", "-", "--store", str(store_path),
                 "--save-images", str(tmp_path / "img")]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["name"] == "toy" and shown["image_size"] == [6, 8] and shown["mask_pixels"] == 6
    assert len(shown["demonstration_list"]) == 1 and shown["demonstration_list"][0]["arm"] == "panda"
    assert all(Path(p).is_file() for p in shown["saved"])
    assert main(["objects", "show", "ladle", "--store", str(store_path)]) == 2
    assert "known objects: screwdriver, toy, spoon" in capsys.readouterr().err


def test_objects_rename_forget_export_import(store_path, tmp_path, capsys, encoder):
    s = str(store_path)
    assert main(["objects", "rename", "toy", "plush toy", "--store", s]) == 0
    assert "re-encoded" in capsys.readouterr().out
    with ObjectStore(store_path) as store:
        renamed = store.get_object("plush toy")
        np.testing.assert_allclose(renamed.name_embedding, encoder.encode_one("plush toy"), atol=1e-5)
        assert [d.object_name for d in store.list_demonstrations()] == ["plush toy"]

    archive = tmp_path / "backup.zip"
    assert main(["objects", "export", str(archive), "--store", s]) == 0
    assert zipfile.is_zipfile(archive)
    assert main(["objects", "forget", "plush toy", "--store", s]) == 0
    assert "1 demonstration(s)" in capsys.readouterr().out
    assert main(["objects", "forget", "plush toy", "--store", s]) == 2

    assert main(["objects", "import", str(archive), "--store", s]) == 2  # screwdriver, spoon exist
    assert "nothing was imported" in capsys.readouterr().err
    assert main(["objects", "import", str(archive), "--replace", "--store", s]) == 0
    with ObjectStore(store_path) as store:
        assert sorted(store.object_names()) == ["plush toy", "screwdriver", "spoon"]
        assert len(store.list_demonstrations("plush toy")) == 1

    fresh = tmp_path / "fresh.db"
    assert main(["objects", "import", str(archive), "--store", str(fresh)]) == 0
    assert "imported 3 object(s)" in capsys.readouterr().out


def test_objects_on_a_foreign_file_is_a_clear_error(tmp_path, capsys):
    foreign = tmp_path / "photos.db"
    foreign.write_bytes(b"JFIF" * 100)
    assert main(["objects", "list", "--store", str(foreign)]) == 2
    err = capsys.readouterr().err
    assert str(foreign) in err and "not an SQLite database" in err
    assert foreign.read_bytes() == b"JFIF" * 100


def test_bench_sets_are_disjoint_and_outcomes_are_counted():
    from graspdiagram.bench import voice as bench
    from graspdiagram.language.interpret import Interpretation

    dev, seen = bench.set_config("dev"), bench.set_config("dev-seen")
    assert not set(dev.known_objects + dev.new_objects) & set(seen.known_objects + seen.new_objects)
    assert not set(dev.pick_templates + dev.learn_templates) & set(seen.pick_templates + seen.learn_templates)
    assert not set(dev.voices) & set(seen.voices) and not set(dev.speeds_wpm) & set(seen.speeds_wpm)
    assert len({dev.seed, seen.seed, bench.set_config("eval").seed}) == 3
    commands = bench.make_commands(dev)
    assert len(commands) == 4 * 2 * 3 * 10 and {c.intent for c in commands} == {"pick", "learn"}

    pick = bench.SpokenCommand("pick up the fork", "pick", "fork", "en-us", 150, None)
    assert bench.outcome(pick, Interpretation(intent="pick", object="fork", match="fork", ok=True)) == "right"
    assert bench.outcome(pick, Interpretation(intent="pick", object="phone", match="phone", ok=True)) == "wrong"
    assert bench.outcome(pick, Interpretation(intent="pick", object="fork", ok=False)) == "refused"
    learn = bench.SpokenCommand("learn the hair brush", "learn", "hair brush", "en-us", 150, None)
    assert bench.outcome(learn, Interpretation(intent="learn", object="hairbrush", ok=True)) == "right"
    # a learn is right when its name sounds like the one said (the speaker's judgement) ...
    metronome = bench.SpokenCommand("learn the metronome", "learn", "metronome", "en-us", 150, None)
    assert bench.outcome(metronome, Interpretation(intent="learn", object="metro gnome", ok=True)) == "right"
    # ... and wrong when it does not; refused when the robot did not act
    assert bench.outcome(learn, Interpretation(intent="learn", object="hand rush", ok=True)) == "wrong"
    assert bench.outcome(learn, Interpretation(intent="learn", object="hair brush", ok=False)) == "refused"

    rows = [dict(voice="en-us", wpm=150, snr_db=None, intent="pick", got_intent="pick", right=r == "right",
                 outcome=r, latency_s=0.5, clip_s=2.0, window_s=w, in_list=listed, confirm=asked,
                 answer_latency_s=[0.4] if asked else [], turns=int(asked), right_spelt=False,
                 dialogue=[dict(answer="yes", answer_understood=True)] if asked else [])
            for r, w, listed, asked in (("right", 10.0, True, False), ("right", 10.0, False, True),
                                        ("refused", 30.0, False, True), ("wrong", 10.0, True, False))]
    config = bench.VoiceBenchConfig(voices=("en-us",), speeds_wpm=(150,), snr_db=(None,))
    trips = [dict(right=r, outcome="right" if r else "refused", in_list=listed, turns=t)
             for r, listed, t in ((True, False, 0), (False, False, 2), (True, True, 1))]
    report = bench.summarize(config, rows, "test", trips)
    assert report["turns"]["mean"] == 0.5 and report["turns"]["asked"] == 2
    assert report["round_trip"]["round_trip_rate"] == round(2 / 3, 4)
    assert report["round_trip"]["by_list"]["out-of-list"]["accuracy"] == 0.5
    assert "round trip: 2/3" in bench.format_table(report)
    assert (report["accuracy"], report["refused_rate"], report["wrong_action_rate"]) == (0.5, 0.25, 0.25)
    assert report["full_window_rate"] == 0.25  # the clip heard again in the 30 s window
    assert report["table"][0]["n"] == 4 and "refused" in bench.format_table(report)
    # in-list vs out-of-list names, and the commands asked about
    assert report["by_list"]["in-list"] == dict(n=2, right=1, accuracy=0.5, refused_rate=0.0, wrong_action_rate=0.5)
    assert report["by_intent_and_list"]["pick"]["out-of-list"]["refused_rate"] == 0.5
    assert report["by_intent_and_list"]["learn"]["in-list"]["n"] == 0
    assert (report["confirm"]["rate"], report["confirm"]["right"], report["confirm"]["n"]) == (0.5, 1, 2)
    # the set the run came from: a changed voice list makes it external
    assert report["set"]["role"] == "external" and report["set"]["name"] == "dev+changed"
    assert bench.summarize(dev, rows, "test")["set"] == bench.SETS[0].as_json()
    one_pass = bench.summarize(bench.VoiceBenchConfig(first_window_s=None), rows, "test")
    assert one_pass["full_window_rate"] is None
    # a seeded sample of the set's commands is still the set (said so), in the set's order
    sample = bench.set_config("dev", sample=12)
    sampled = bench.make_commands(sample)
    assert len(sampled) == 12 and all(c in commands for c in sampled)
    assert [commands.index(c) for c in sampled] == sorted(commands.index(c) for c in sampled)
    assert bench.bench_set(sample).role == "development" and "sample" in bench.bench_set(sample).what


@pytest.mark.skipif(espeak_path() is None, reason="espeak-ng is not installed (apt-get install espeak-ng)")
def test_bench_voice_refuses_bad_options_before_any_work(tmp_path, capsys):
    out = tmp_path / "voice.json"
    assert main(["bench", "voice", "--json", str(out), "--snr", "loud"]) == 2
    err = capsys.readouterr().err
    assert "noise condition 'loud'" in err and "fix:" in err
    assert main(["bench", "voice", "--json", str(out), "--per-condition", "0"]) == 2
    assert "--per-condition 0 is out of range" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: only the sets of bench/voice.py SETS
        main(["bench", "voice", "--json", str(out), "--set", "bench"])
    assert not out.exists()


@pytest.mark.skipif(espeak_path() is None, reason="espeak-ng is not installed (apt-get install espeak-ng)")
def test_bench_voice_refuses_a_bad_beam_or_sample_before_any_work(tmp_path, capsys):
    out = tmp_path / "voice.json"
    assert main(["bench", "voice", "--json", str(out), "--beam", "0"]) == 2
    assert "--beam 0 is out of range" in capsys.readouterr().err
    assert main(["bench", "voice", "--json", str(out), "--sample", "100000"]) == 2
    err = capsys.readouterr().err
    assert "--sample 100000 is not a sample of the 240 commands of the dev set" in err and "fix:" in err
    assert main(["hear", str(tmp_path / "x.wav"), "--beam", "0"]) == 2
    assert "--beam 0 is out of range" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.skipif(espeak_path() is None, reason="espeak-ng is not installed (apt-get install espeak-ng)")
def test_bench_voice_options_reach_the_recognizer_and_the_report(tmp_path, monkeypatch, capsys):
    """--names-in-prompt, --vad, --beam, --listed-similarity, --no-round-trip and --sample end up in
    the bench's config, in the recognizer it builds (WhisperConfig / RescoreConfig) and in the JSON."""
    from graspdiagram.bench import voice as bench

    seen = {}

    def fake_run(config, progress=True):
        seen["config"] = config
        return {"set": bench.bench_set(config).as_json(), "accuracy": 0.5}

    monkeypatch.setattr(bench, "run_voice_bench", fake_run)
    monkeypatch.setattr(bench, "format_table", lambda report: "table")
    out = tmp_path / "voice.json"
    assert main(["bench", "voice", "--json", str(out), "--names-in-prompt", "--vad", "--beam", "3",
                 "--listed-similarity", "spelling", "--no-round-trip", "--sample", "12", "--sample-seed", "3"]) == 0
    config = seen["config"]
    assert (config.names_in_prompt, config.vad, config.beam_size, config.listed_similarity, config.round_trip,
            config.sample, config.sample_seed) == (True, True, 3, "spelling", False, 12, 3)
    report = json.loads(out.read_text())
    assert report["set"]["role"] == "development" and "sample (seed 3) of 12" in report["set"]["what"]
    assert report["run"]["config"]["bench"]["names_in_prompt"] is True  # the record names the settings
    recognizer = bench.make_recognizer(config)  # built, not loaded
    assert (recognizer.whisper.config.names_in_prompt, recognizer.whisper.config.vad,
            recognizer.whisper.config.beam_size, recognizer.config.listed_similarity) == (True, True, 3, "spelling")
    default = bench.make_recognizer(bench.set_config("dev"))
    assert (default.whisper.config.names_in_prompt, default.whisper.config.vad,
            default.whisper.config.beam_size) == (False, False, 5)
