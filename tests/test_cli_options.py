"""One CLI convention: `--json PATH` (`-`: stdout), `--store PATH`, arm names from the registry,
and bad values refused as errors with a fix before any work starts."""

import argparse
import json
from pathlib import Path

import pytest

from graspdiagram.cli import build_parser, main
from graspdiagram.station.arms import ARMS


def _parsers(parser: argparse.ArgumentParser, path=()):
    """(command words, parser) for every sub-command, nested ones included."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _parsers(child, (*path, name))


def _options(flag: str):
    for path, parser in _parsers(build_parser()):
        for action in parser._actions:
            if flag in action.option_strings:
                yield " ".join(path), action


def test_every_json_option_takes_a_path():
    found = dict(_options("--json"))
    assert {"sim", "demo", "hear", "hands", "segment", "learn", "objects list", "objects show",
            "bench station", "bench cpcvv", "bench voice"} <= set(found)
    for command, action in found.items():
        assert action.nargs is None and action.type is Path, f"{command}: --json is not a PATH option"


def test_every_store_option_is_a_path_with_the_default_store():
    found = dict(_options("--store"))
    assert {"demo", "hear", "learn", "objects list", "objects forget", "objects import"} <= set(found)
    for command, action in found.items():
        # None: ObjectStore(None) opens paths.default_store_path()
        assert action.type is Path and action.default is None, command


def test_arm_choices_are_the_arm_registry():
    found = dict(_options("--arm"))
    assert {"sim", "demo", "bench station", "bench single-demo", "bench single-demo-training"} <= set(found)
    for command, action in found.items():
        assert list(action.choices) == list(ARMS), command
    assert found["bench station"].default == list(ARMS)  # every arm unless told


def _store(tmp_path) -> str:
    return str(tmp_path / "objects.db")


def test_json_dash_prints_one_document_and_the_summary_goes_to_stderr(tmp_path, capsys):
    assert main(["objects", "list", "--store", _store(tmp_path), "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == {"store": _store(tmp_path), "objects": []}
    assert "0 object(s)" in captured.err


def test_json_path_writes_a_file(tmp_path, capsys):
    report = tmp_path / "sub" / "list.json"
    assert main(["objects", "list", "--store", _store(tmp_path), "--json", str(report)]) == 0
    assert json.loads(report.read_text())["objects"] == []
    out = capsys.readouterr().out
    assert "0 object(s)" in out and f"wrote {report}" in out
    assert not (Path.cwd() / "-").exists()


@pytest.mark.parametrize("argv, words", [
    (["train", "cpcvv", "--data", "nowhere", "--out", "o", "--test-fraction", "1.5"], "--test-fraction"),
    (["train", "cpcvv", "--data", "nowhere", "--out", "o", "--test-fraction", "0"], "--test-fraction"),
    (["train", "cpcvv", "--data", "nowhere", "--out", "o", "--freeze", "18"], "--freeze"),
    (["train", "cpcvv", "--data", "nowhere", "--out", "o", "--backbone", "convnext_small", "--freeze", "9"],
     "--freeze"),
    (["train", "cpcvv", "--data", "nowhere", "--out", "o", "--k", "1"], "--k"),
    (["train", "cpcvv", "--data", "nowhere", "--out", "o", "--epochs", "0"], "--epochs"),
    (["bench", "cpcvv", "--data", "nowhere", "--json", "-", "--ways", "1"], "--ways"),
    (["bench", "colour", "--data", "nowhere", "--json", "-", "--ways", "0"], "--ways"),
    (["bench", "single-demo", "--arm", "panda", "--json", "-", "--trials", "0"], "--trials"),
    (["bench", "single-demo-training", "--json", "-", "--seeds", "0"], "--seeds"),
    (["bench", "station", "--json", "-", "--runs", "0"], "--runs"),
    (["bench", "station", "--json", "-", "--seed", "4995", "--grasp-trials", "10"], "--seed"),
    (["bench", "station", "--json", "-", "--set", "eval", "--seed", "-1"], "--seed"),
    (["bench", "registration", "--json", "-", "--random-urdf-scenes", "5"], "evaluation data"),
    (["bench", "registration", "--json", "-", "--set", "dev", "--seed", "4990"], "--seed"),
    (["segment", "missing.png", "--out", "m.png", "--point", "3;4"], "the point"),
    (["segment", "missing.png", "--out", "m.png", "--point=-3,4"], "outside the image"),
    (["sim", "--duration", "0", "--headless"], "--duration"),
    (["data", "synth", "--out", "nowhere", "--classes", "0"], "--classes"),
])
def test_bad_values_are_errors_with_a_fix_before_any_work(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written: the values are refused first
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "fix:" in err and words in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_point_outside_the_image_is_refused_after_reading_it(tmp_path, capsys):
    import cv2
    import numpy as np

    image = tmp_path / "scene.png"
    cv2.imwrite(str(image), np.zeros((40, 60, 3), np.uint8))
    assert main(["segment", str(image), "--out", str(tmp_path / "m.png"), "--point", "60,10"]) == 2
    err = capsys.readouterr().err
    assert "outside the 60x40 image" in err and "X below 60" in err
    assert not (tmp_path / "m.png").exists()
