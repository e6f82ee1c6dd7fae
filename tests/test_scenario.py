"""Typed YAML scenarios: shipped files load, placement is reproducible, bad input is explained."""

from pathlib import Path

import numpy as np
import pytest

from graspdiagram.errors import ScenarioError
from graspdiagram.scenario import ObjectPlacement, RandomPlacement, Scenario, load_scenario, resolve_placements

DIAGRAMS = Path(__file__).resolve().parent.parent / "diagrams"


@pytest.mark.parametrize("path", sorted(DIAGRAMS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenarios_load(path):
    scenario = load_scenario(path)
    assert scenario.arm in ("panda", "gen3")
    placements = resolve_placements(scenario)
    assert len(placements) == len(scenario.objects)
    assert len({name for name, _, _ in placements}) == len(placements)  # unique instance names


def test_random_placement_is_reproducible_from_the_seed():
    def poses(seed):
        scenario = Scenario(objects=[ObjectPlacement("mug"), ObjectPlacement("spoon")], placement=RandomPlacement(seed=seed))
        return np.array([X.GetAsMatrix4() for _, _, X in resolve_placements(scenario)])

    assert np.array_equal(poses(5), poses(5))
    assert not np.allclose(poses(5), poses(6))


def test_random_placements_stay_in_the_workspace_and_apart():
    scenario = Scenario(objects=[ObjectPlacement(n) for n in ("mug", "spoon", "battery")], placement=RandomPlacement(seed=2))
    ws = scenario.placement.workspace
    xy = np.array([X.translation()[:2] for _, _, X in resolve_placements(scenario)])
    assert np.all((xy[:, 0] >= ws.x[0]) & (xy[:, 0] <= ws.x[1]) & (xy[:, 1] >= ws.y[0]) & (xy[:, 1] <= ws.y[1]))
    assert min(np.linalg.norm(a - b) for i, a in enumerate(xy) for b in xy[i + 1:]) > 0.05


def test_overlapping_objects_are_stacked():
    scenario = load_scenario(text="""
objects: [{name: small_box}, {name: wood_block}]
placement: {allow_overlap: true, workspace: {x: [0.5, 0.5], y: [0.0, 0.0]}}
""")
    (_, _, X1), (_, _, X2) = resolve_placements(scenario)
    assert X2.translation()[2] > X1.translation()[2] + 0.04  # the block starts on the box


def test_duplicate_objects_get_unique_instance_names():
    scenario = load_scenario(text="objects: [{name: screw_long}, {name: screw_long}]\nplacement: {seed: 1}")
    assert [n for n, _, _ in resolve_placements(scenario)] == ["screw_long", "screw_long_1"]


@pytest.mark.parametrize(
    "text, words",
    [
        ("arm: ur5", ["unknown arm 'ur5'", "gen3, panda"]),
        ("armm: panda", ["unknown field 'armm'", "arm"]),
        ("objects: [{name: unicorn}]", ["objects[0].name", "unknown object 'unicorn'"]),
        ("objects: [{name: /no/such/file.sdf}]", ["objects[0].name", "does not exist"]),
        ("time_step: fast", ["time_step", "must be a number"]),
        ("objects: {name: mug}", ["objects", "must be a list"]),
        ("objects: [{name: mug, pose: {xyz: [1, a, 0]}}]", ["objects[0].pose.xyz[1]"]),
        ("camera: {fps: 0}", ["camera", "positive"]),
        ("initial_q: [0, 1]", ["initial_q", "7 joint angles"]),
        ("arm: [panda", ["not valid YAML"]),
        ("placement: {workspace: {x: [0.7, 0.3]}}", ["placement.workspace.x", "low <= high"]),
    ],
)
def test_bad_scenarios_name_the_field_and_the_fix(text, words):
    with pytest.raises(ScenarioError) as err:
        load_scenario(text=text)
    message = str(err.value)
    for word in words:
        assert word in message
    assert err.value.fix


def test_missing_scenario_file():
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario("/no/such/scenario.yaml")


def test_user_object_file_can_be_placed(tmp_path):
    sdf = tmp_path / "peg.sdf"
    sdf.write_text("""<?xml version="1.0"?>
<sdf version="1.9"><model name="peg"><link name="peg">
<inertial><mass>0.05</mass><inertia><ixx>1e-5</ixx><iyy>1e-5</iyy><izz>1e-5</izz></inertia></inertial>
<collision name="c"><geometry><box><size>0.02 0.02 0.05</size></box></geometry></collision>
<visual name="v"><geometry><box><size>0.02 0.02 0.05</size></box></geometry></visual>
</link></model></sdf>""")
    scenario = load_scenario(text=f"objects: [{{name: {sdf}}}]")
    (name, model, _), = resolve_placements(scenario)
    assert name == "peg" and model == str(sdf)
