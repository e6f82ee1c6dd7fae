"""Benches name the set they ran on (docs/evaluation.md): seeds and objects of the grasp and
registration sets, and which set a CP-CVV data folder is, read from its render manifest."""

import json

import pytest

from graspdiagram.bench.cpcvv import classify_cpcvv_data, training_class_names
from graspdiagram.bench.colour import classify_colour_data
from graspdiagram.bench.sets import (
    GRASP_DEV_OBJECTS,
    GRASP_EVAL_OBJECTS,
    choose_set,
    grasp_sets,
    registration_sets,
)
from graspdiagram.cli import main
from graspdiagram.errors import GraspDiagramError
from graspdiagram.paths import models_dir
from graspdiagram.station.objects import object_names


def test_grasp_sets_split_the_shipped_objects():
    assert set(GRASP_DEV_OBJECTS).isdisjoint(GRASP_EVAL_OBJECTS)
    assert sorted(GRASP_DEV_OBJECTS + GRASP_EVAL_OBJECTS) == object_names()


def test_seeds_count_from_the_sets_first_and_stay_inside_it():
    sets = grasp_sets("station")
    dev = choose_set(sets, "dev", 4990, 10)
    assert dev.seeds == range(4990, 5000) and dev.set.role == "development"
    assert dev.objects == GRASP_DEV_OBJECTS
    ev = choose_set(sets, "eval", 5, 3)
    assert ev.seeds == range(5005, 5008) and ev.set.role == "evaluation"
    assert ev.objects == GRASP_EVAL_OBJECTS
    with pytest.raises(GraspDiagramError, match="leaves the set's seeds 0..4999") as err:
        choose_set(sets, "dev", 4991, 10)
    assert "--seed from 0 to 4990" in err.value.fix
    with pytest.raises(GraspDiagramError):
        choose_set(registration_sets(), "eval", -1, 1)


def test_objects_a_user_names_make_the_set_external():
    chosen = choose_set(grasp_sets("single-demo"), "eval", 0, 2, ["mug", "banana"])
    assert chosen.set.role == "external" and chosen.set.bench == "single-demo"
    assert chosen.objects == ("mug", "banana") and chosen.seeds == range(5000, 5002)
    assert "set: single-demo/external (data outside the project's sets" in chosen.set.announce()


CARD = {"data": {"generator": "graspdiagram.data.synth_classes", "generator_version": 2, "generator_seed": 0},
        "split": {"seed": 0, "test_fraction": 0.1, "test_classes": ["s0002_box"],
                  "slots": [["s0000_mug"], ["s0001_cone"]]}}


def _render(tmp_path, name: str, **manifest):
    root = tmp_path / name
    root.mkdir()
    (root / "render_manifest.json").write_text(json.dumps(manifest))
    return root


def _synth(tmp_path, name, seed, version=2):
    return _render(tmp_path, name, generator="graspdiagram.data.synth_classes", generator_seed=seed,
                   generator_version=version, models_root=str(tmp_path / name / "_models"))


def test_a_synth_render_is_synth_test_for_its_weights_and_synth_dev_with_another_seed(tmp_path):
    same, other = _synth(tmp_path, "s0", 0), _synth(tmp_path, "s7", 7)
    assert classify_cpcvv_data(same, CARD).name == "synth-test"
    assert classify_cpcvv_data(same, CARD).role == "evaluation"
    assert classify_cpcvv_data(other, CARD).name == "synth-dev"
    assert classify_cpcvv_data(other, CARD).role == "development"
    # trained ones included: not the held-out test any more
    assert classify_cpcvv_data(same, CARD, include_training_classes=True).role == "external"
    # another generator version is another generator: external
    assert classify_cpcvv_data(_synth(tmp_path, "v3", 0, version=3), CARD).role == "external"


def test_class_names_of_another_seed_are_not_taken_for_training_classes(tmp_path):
    # s0000_mug of seed 7 is another shape than the trained s0000_mug of seed 0
    other = classify_cpcvv_data(_synth(tmp_path, "s7", 7), CARD)
    assert training_class_names(other, CARD) == set()
    same = classify_cpcvv_data(_synth(tmp_path, "s0", 0), CARD)
    assert training_class_names(same, CARD) == {"s0000_mug", "s0001_cone"}


def test_model_renders_are_random_urdfs_household_or_external(tmp_path):
    urdfs = _render(tmp_path, "urdfs", models_root="/venv/lib/python3.11/site-packages/pybullet_data/random_urdfs")
    assert classify_cpcvv_data(urdfs, CARD).name == "random_urdfs"
    sub = _render(tmp_path, "urdfs_sub", models_root="/x/pybullet_data/random_urdfs/012")
    assert classify_cpcvv_data(sub, CARD).name == "random_urdfs"
    household = _render(tmp_path, "household", models_root=str(models_dir() / "objects"))
    assert classify_cpcvv_data(household, CARD).name == "household"
    relative = _render(tmp_path, "household_rel", models_root="models/objects")  # as the README runs it
    assert classify_cpcvv_data(relative, CARD).name == "household"
    mine = _render(tmp_path, "mine", models_root=str(tmp_path / "my_models"))
    assert classify_cpcvv_data(mine, CARD).role == "external"
    bare = tmp_path / "bare"
    bare.mkdir()
    assert "no render_manifest.json" in classify_cpcvv_data(bare, CARD).what


def test_colour_splits_of_the_training_render(tmp_path):
    same = _synth(tmp_path, "s0", 0)
    assert classify_colour_data(same, CARD, "train", 0.1, 0).name == "validation"
    assert classify_colour_data(same, CARD, "train", 0.1, 0).role == "development"
    assert classify_colour_data(same, CARD, "test", 0.1, 0).name == "synth-test"
    assert classify_colour_data(same, CARD, "all", 0.1, 0).role == "external"
    assert classify_colour_data(same, CARD, "test", 0.2, 0).role == "external"  # not the weights' split
    assert classify_colour_data(_synth(tmp_path, "s7", 7), CARD, "all", 0.1, 0).name == "synth-dev"
    assert classify_colour_data(same, CARD, "train", 0.1, 0).bench == "colour"


def test_bench_station_reports_its_set_and_picks_the_sets_objects(capsys):
    assert main(["bench", "station", "--arm", "panda", "--runs", "1", "--seconds", "0.2", "--grasp-trials", "2",
                 "--set", "eval", "--seed", "3", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("set: station/eval (evaluation set: reports only")
    result = json.loads(captured.out)
    assert result["set"] == {"bench": "station", "name": "eval", "role": "evaluation",
                             "what": result["set"]["what"]}
    rows = result["panda"]["grasp_rows"]
    assert [(r["seed"], r["object"]) for r in rows] == [(5003, GRASP_EVAL_OBJECTS[0]), (5004, GRASP_EVAL_OBJECTS[1])]
    for r in rows:  # the judge's errors in bench imitation's units
        assert r["grip_error_cm"] == pytest.approx(100 * r["position_error"], abs=1e-3)
    assert "grip_error_cm_median" in result["panda"] and "grip_angle_deg_p90" in result["panda"]
    run = _check_run(result)
    assert run["config"]["grasp_trials"] == 2 and run["config"]["first_seed"] == 5003
    assert run["config"]["objects"] == list(GRASP_EVAL_OBJECTS) and run["scenario"]["sha256"]


def test_bench_registration_reports_its_set_and_run(capsys):
    assert main(["bench", "registration", "--registrations", "1", "--scenes", "1", "--seed", "2", "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["set"]["bench"] == "registration" and result["set"]["role"] == "development"
    run = _check_run(result)
    assert run["config"]["bench"]["registrations"] == 1 and run["config"]["first_seed"] == 2
    assert "plane_iterations" in run["config"]["bench"]["segmenter"]


def _check_run(result: dict) -> dict:
    """The run record (bench.provenance): the code, the configuration and the machine."""
    run = result["run"]
    assert len(run["commit"]) == 40 and isinstance(run["dirty"], bool)
    assert run["config"] and run["machine"]["cpu_model"]
    assert len(run["machine"]["load_average_end"]) == 3
    return run
