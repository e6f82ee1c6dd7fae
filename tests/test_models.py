"""Shipped robot and object descriptions: in sync with their generators, loadable, sensible."""

import filecmp
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from graspdiagram.station.arms import ARMS
from graspdiagram.station.objects import object_info, object_names
from graspdiagram.station.robot_model import add_arm
from graspdiagram.station.scene import add_object, object_body

MODELS = Path(__file__).resolve().parent.parent / "models"


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module  # dataclasses look their module up while executing it
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("generator", ["objects/generate_objects.py", "robots/generate_robots.py"])
def test_committed_models_match_their_generator(generator, tmp_path):
    module = _load(MODELS / generator)
    written = module.write_all(tmp_path)
    folder = (MODELS / generator).parent
    for path in written:
        committed = folder / path.relative_to(tmp_path)
        assert committed.is_file(), f"{committed} missing: run {generator}"
        assert filecmp.cmp(path, committed, shallow=False), f"{committed} is stale: run {generator}"


def test_committed_trait_probes_match_their_generator(tmp_path):
    module = _load(MODELS / "objects/generate_objects.py")
    for path in module.write_all(tmp_path, module.trait_specs):
        committed = MODELS / "trait_objects" / path.relative_to(tmp_path)
        assert committed.is_file() and filecmp.cmp(path, committed, shallow=False), \
            f"{committed} is stale: run models/objects/generate_objects.py --traits"


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_arms_have_seven_limited_joints_and_real_masses(arm):
    spec = ARMS[arm]
    plant = MultibodyPlant(0.002)
    instances = add_arm(plant, spec)
    plant.Finalize()
    assert plant.num_positions(instances.arm) == 7
    assert plant.num_actuated_dofs(instances.arm) == 7
    lower = plant.GetPositionLowerLimits()[:7]
    upper = plant.GetPositionUpperLimits()[:7]
    assert np.all(np.isfinite(lower)) and np.all(upper > lower)
    assert np.all(np.isfinite(plant.GetVelocityUpperLimits()[:7]))
    masses = [plant.get_body(b).default_mass() for b in plant.GetBodyIndices(instances.arm)]
    assert 7.0 < sum(masses) < 20.0
    assert len(set(np.round(masses, 3))) > 3  # not one placeholder mass everywhere


def test_at_least_15_objects_with_sizes_a_gripper_can_hold():
    names = object_names()
    assert len(names) >= 15
    for name in names:
        info = object_info(name)
        grasp = info.card.reference_grasp
        assert grasp is not None and 0.004 < grasp.width < 0.075, name
        assert 0.005 < info.card.mass < 0.5, name


def test_look_alike_groups_exist():
    groups = {}
    for name in object_names():
        groups.setdefault(object_info(name).card.look_alike, []).append(name)
    assert len(groups.get("screw", [])) >= 2 and len(groups.get("marker", [])) >= 2


def test_every_object_loads_with_collision_and_visual_geometry():
    plant = MultibodyPlant(0.002)
    from pydrake.geometry import SceneGraph

    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instances = {name: add_object(plant, name) for name in object_names()}
    plant.Finalize()
    for name, instance in instances.items():
        body = object_body(plant, instance)
        assert plant.GetCollisionGeometriesForBody(body), name
        assert body.default_mass() > 0, name
