"""Typed YAML scenarios: shipped files load, Drake's config structs round-trip, placement is
reproducible, bad input is explained."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.sensors import CameraConfig

from graspdiagram.errors import ScenarioError
from graspdiagram.scenario import (
    WRIST_CAMERA,
    ObjectPlacement,
    RandomPlacement,
    Scenario,
    default_wrist_camera,
    load_scenario,
)
from graspdiagram.station.placement import model_of_instance, resolve_placements

DIAGRAMS = Path(__file__).resolve().parent.parent / "diagrams"


@pytest.mark.parametrize("path", sorted(DIAGRAMS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenarios_load(path):
    scenario = load_scenario(path)
    assert scenario.arm in ("panda", "gen3")
    placements = resolve_placements(scenario)
    assert len(placements) == len(scenario.objects)
    assert len({p.instance for p in placements}) == len(placements)  # unique instance names
    assert isinstance(scenario.plant_config, MultibodyPlantConfig)
    assert isinstance(scenario.cameras[WRIST_CAMERA], CameraConfig)


def test_random_placement_is_reproducible_from_the_seed():
    def poses(seed):
        scenario = Scenario(objects=[ObjectPlacement("mug"), ObjectPlacement("spoon")], placement=RandomPlacement(seed=seed))
        return np.array([p.X_WO.GetAsMatrix4() for p in resolve_placements(scenario)])

    assert np.array_equal(poses(5), poses(5))
    assert not np.allclose(poses(5), poses(6))


def test_random_placements_stay_in_the_workspace_and_apart():
    scenario = Scenario(objects=[ObjectPlacement(n) for n in ("mug", "spoon", "battery")], placement=RandomPlacement(seed=2))
    ws = scenario.placement.workspace
    xy = np.array([p.X_WO.translation()[:2] for p in resolve_placements(scenario)])
    assert np.all((xy[:, 0] >= ws.x[0]) & (xy[:, 0] <= ws.x[1]) & (xy[:, 1] >= ws.y[0]) & (xy[:, 1] <= ws.y[1]))
    assert min(np.linalg.norm(a - b) for i, a in enumerate(xy) for b in xy[i + 1:]) > 0.05


def test_overlapping_objects_are_stacked():
    scenario = load_scenario(text="""
objects: [{name: small_box}, {name: wood_block}]
placement: {allow_overlap: true, workspace: {x: [0.5, 0.5], y: [0.0, 0.0]}}
""")
    box, block = resolve_placements(scenario)
    assert block.X_WO.translation()[2] > box.X_WO.translation()[2] + 0.04  # the block starts on the box


def test_duplicate_objects_get_unique_instance_names():
    scenario = load_scenario(text="objects: [{name: screw_long}, {name: screw_long}]\nplacement: {seed: 1}")
    assert [p.instance for p in resolve_placements(scenario)] == ["screw_long", "screw_long_1"]
    assert model_of_instance(scenario, "screw_long_1") == "screw_long"
    with pytest.raises(ScenarioError, match="screw_long, screw_long_1"):
        model_of_instance(scenario, "screw")


@pytest.mark.parametrize(
    "text, words",
    [
        ("armm: panda", ["unknown field 'armm'", "arm"]),
        ("time_step: 0.001", ["unknown field 'time_step'", "plant_config"]),
        ("plant_config: {time_step: fast}", ["plant_config.time_step", "must be a number"]),
        ("plant_config: {time_stepp: 0.001}", ["unknown field 'plant_config.time_stepp'", "MultibodyPlantConfig", "time_step"]),
        ("plant_config: {time_step: 0}", ["plant_config.time_step", "positive"]),
        ("simulator_config: {target_realtime_rat: 1}", ["simulator_config.target_realtime_rat", "target_realtime_rate"]),
        ("visualization: {publish_period: -1}", ["visualization.publish_period", "positive"]),
        ("visualization: {publish_contact: true}", ["visualization.publish_contact'", "publish_contacts"]),
        ("cameras: {wrist: {widht: 320}}", ["unknown field 'cameras.wrist.widht'", "CameraConfig", "width"]),
        ("cameras: {wrist: {width: wide}}", ["cameras.wrist.width", "must be an integer"]),
        ("cameras: {wrist: {fps: 0}}", ["cameras.wrist", "positive"]),
        ("cameras: {wrist: {focal: !FovDegrees {z: 3}}}", ["unknown field 'cameras.wrist.focal.z'", "x, y"]),
        ("cameras: {wrist: {focal: !Fov {y: 3}}}", ["cameras.wrist.focal", "!FovDegrees"]),
        ("cameras: {top: {X_PB: {translation: [0, 0, up]}}}", ["cameras.top.X_PB.translation[2]", "number"]),
        ("cameras: [wrist]", ["cameras", "must be a mapping"]),
        ("objects: {name: mug}", ["objects", "must be a list"]),
        ("objects: [{name: mug, pose: {xyz: [1, a, 0]}}]", ["objects[0].pose.xyz[1]"]),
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


@pytest.mark.parametrize(
    "text, words",
    [
        ("objects: [{name: unicorn}]", ["objects[0].name", "unknown object 'unicorn'"]),
        ("objects: [{name: mug}, {name: /no/such/file.sdf}]", ["objects[1].name", "does not exist"]),
    ],
)
def test_unknown_objects_are_named_when_placed(text, words):
    scenario = load_scenario(text=text)  # the names are checked against the catalogue in the station
    with pytest.raises(ScenarioError) as err:
        resolve_placements(scenario)
    for word in words:
        assert word in str(err.value)
    assert err.value.fix


def test_drake_configs_round_trip_through_yaml():
    text = """
plant_config: {time_step: 0.004, contact_model: point, discrete_contact_approximation: sap}
simulator_config: {target_realtime_rate: 0.5, publish_every_time_step: true}
visualization: {publish_period: 0.1, publish_contacts: true}
cameras:
  wrist: {width: 320, fps: 5, focal: !FovDegrees {y: 30}, z_far: 1.5}
  top:
    width: 200
    height: 100
    X_PB: {translation: [0.4, 0.0, 1.0], rotation: !Rpy {deg: [180, 0, 90]}}
"""
    scenario = load_scenario(text=text)
    assert scenario.plant_config.time_step == 0.004
    assert scenario.plant_config.contact_model == "point"
    assert scenario.plant_config.discrete_contact_approximation == "sap"
    assert scenario.simulator_config.target_realtime_rate == 0.5
    assert scenario.simulator_config.publish_every_time_step
    assert scenario.visualization.publish_period == 0.1 and scenario.visualization.publish_contacts
    wrist, top = scenario.cameras["wrist"], scenario.cameras["top"]
    assert (wrist.width, wrist.fps, wrist.focal.y, wrist.z_far) == (320, 5.0, 30.0, 1.5)
    # Fields the file leaves out keep graspdiagram's wrist defaults, not Drake's.
    default = default_wrist_camera()
    assert (wrist.height, wrist.z_near, wrist.depth, wrist.renderer_class) == (
        default.height, default.z_near, True, default.renderer_class)
    assert (top.width, top.height) == (200, 100)
    assert np.allclose(top.X_PB.translation, [0.4, 0.0, 1.0])
    # Written back out and read again, everything is the same.
    again = load_scenario(text=yaml_dump_typed(scenario))
    assert yaml_dump_typed(again) == yaml_dump_typed(scenario)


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
    (placement,) = resolve_placements(scenario)
    assert placement.instance == "peg" and placement.model == str(sdf)
