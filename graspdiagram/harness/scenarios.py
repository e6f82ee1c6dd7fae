"""The scenario a simulated session runs in: the base scenario's arm and Drake configs on a table
large enough to set every object aside on, where the objects start (shared by the demo, the
benches, the examples and the tests)."""

from __future__ import annotations

import dataclasses

import numpy as np

from graspdiagram.scenario import ObjectPlacement, Pose, Scenario, TableConfig
from graspdiagram.simulated.person import aside_poses
from graspdiagram.station.objects import object_info

# Room for the objects set aside beyond the arm's views (simulated/person.py's aside lanes).
ROOMY_TABLE = TableConfig(size=[1.6, 1.8, 0.05], center_xy=[0.45, 0.0])


def instance_names(models: list[str]) -> list[str]:
    """The instance each model gets: its card's name."""
    return [object_info(m).name for m in models]


def tabletop_scenario(base: Scenario, models: list[str]) -> Scenario:
    """`base` with `models` set aside on a roomy table (each instance named by its card)."""
    names = instance_names(models)
    table = dataclasses.replace(base.table, size=ROOMY_TABLE.size, center_xy=ROOMY_TABLE.center_xy)
    aside = aside_poses(dict(zip(names, models)))
    placements = []
    for model, name in zip(models, names):
        X = aside[name]
        rpy = np.degrees(X.rotation().ToRollPitchYaw().vector()).tolist()
        placements.append(ObjectPlacement(model, name, Pose(X.translation().tolist(), rpy)))
    return dataclasses.replace(base, objects=placements, table=table)
