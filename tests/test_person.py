"""The simulated person's table: where objects wait, and the seeded clutter it makes."""

import itertools

import numpy as np

from graspdiagram.simulated.person import PersonConfig, aside_poses
from graspdiagram.station.objects import object_info, object_names


def test_objects_set_aside_never_overlap_and_stay_out_of_the_arms_views():
    models = {name: name for name in object_names()}  # all 18 shipped objects
    poses = aside_poses(models)
    assert set(poses) == set(models)
    for a, b in itertools.combinations(poses, 2):
        gap = np.linalg.norm(poses[a].translation()[:2] - poses[b].translation()[:2])
        reach = object_info(a).card.footprint_radius + object_info(b).card.footprint_radius
        assert gap >= reach, (a, b)
    for name, X in poses.items():
        r = object_info(name).card.footprint_radius
        assert X.translation()[0] - r > 0.72  # the wrist camera's views end at x = 0.72 m
        assert abs(X.translation()[1]) + r <= 0.9  # on harness/scenarios.py's roomy table


def test_too_many_objects_to_set_aside_is_a_clear_error():
    import pytest

    from graspdiagram.errors import GraspDiagramError

    models = {f"copy{i}": "bottle" for i in range(200)}
    with pytest.raises(GraspDiagramError, match="no room to set 200 objects aside"):
        aside_poses(models, PersonConfig())
