"""Where a scenario's objects start: fixed poses as given, the rest drawn from the placement seed.

This is the part of a scenario that needs the object catalogue (footprints and heights from
object.yaml), so it lives in the station beside the catalogue, above graspdiagram.scenario.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from graspdiagram.errors import GraspDiagramError, ScenarioError
from graspdiagram.scenario import Scenario
from graspdiagram.station.objects import ObjectInfo, object_info


@dataclass(frozen=True)
class Placement:
    instance: str  # unique model instance name in the scene
    model: str  # the scenario's object name or model path
    X_WO: RigidTransform


def _object_infos(scenario: Scenario) -> list[ObjectInfo]:
    infos = []
    for i, obj in enumerate(scenario.objects):
        try:
            infos.append(object_info(obj.name))
        except GraspDiagramError as err:
            raise ScenarioError(f"objects[{i}].name: {err.problem}", err.fix) from err
    return infos


def resolve_placements(scenario: Scenario) -> list[Placement]:
    """A Placement for every object, deterministic for a given scenario. Raises ScenarioError
    naming objects[i].name for an unknown object."""
    rng = np.random.default_rng(scenario.placement.seed)
    ws = scenario.placement.workspace
    placed: list[tuple[np.ndarray, float, float]] = []  # (xy, radius, top z)
    out = []
    used_names: dict[str, int] = {}
    for obj, info in zip(scenario.objects, _object_infos(scenario)):
        base = obj.instance or info.name
        count = used_names.get(base, 0)
        used_names[base] = count + 1
        instance = base if count == 0 else f"{base}_{count}"
        radius, height = info.card.footprint_radius, info.card.height
        if obj.pose is not None:
            X = obj.pose.to_rigid_transform()
            placed.append((X.translation()[:2], radius, X.translation()[2] + height))
            out.append(Placement(instance, obj.name, X))
            continue
        for _attempt in range(200):
            xy = np.array([rng.uniform(*ws.x), rng.uniform(*ws.y)])
            clear = all(
                np.linalg.norm(xy - other) >= radius + r + scenario.placement.gap
                for other, r, _ in placed
            )
            if clear or scenario.placement.allow_overlap:
                break
        else:
            raise ScenarioError(
                f"cannot place '{instance}' without overlap in the workspace after 200 tries",
                "enlarge placement.workspace, place fewer objects, or set placement.allow_overlap: true",
            )
        yaw = math.radians(rng.uniform(*ws.yaw_deg))
        # Overlapping objects start on top of what they overlap and settle in simulation.
        z = 0.001 + max(
            [top for other, r, top in placed if np.linalg.norm(xy - other) < radius + r] or [0.0]
        )
        X = RigidTransform(RollPitchYaw(0, 0, yaw), [xy[0], xy[1], z])
        placed.append((xy, radius, z + height))
        out.append(Placement(instance, obj.name, X))
    return out


def model_of_instance(scenario: Scenario, instance: str) -> str:
    """The model (name or path) behind an object instance name of resolve_placements."""
    placements = resolve_placements(scenario)
    for placement in placements:
        if placement.instance == instance:
            return placement.model
    raise ScenarioError(
        f"no object instance '{instance}' in the scenario",
        "use one of: " + ", ".join(p.instance for p in placements),
    )
