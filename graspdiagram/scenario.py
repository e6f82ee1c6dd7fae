"""Typed scenarios: which arm, which objects where, the camera, time steps (YAML on dataclasses).

Loaded with pydrake's yaml_load_typed, as in Drake's hardware_sim example; every field has a
default, so a scenario file names only what it changes. See diagrams/*.yaml.
"""


import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from graspdiagram.errors import GraspDiagramError, ScenarioError
from graspdiagram.station.scene import TableConfig


@dataclass
class Pose:
    """A pose in W: position (m) and roll-pitch-yaw (degrees)."""

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def to_rigid_transform(self):
        from pydrake.math import RigidTransform, RollPitchYaw

        return RigidTransform(RollPitchYaw(np.radians(self.rpy_deg)), np.asarray(self.xyz, float))


@dataclass
class ObjectPlacement:
    name: str = ""  # a shipped object name (models/objects) or a .sdf/.urdf path
    instance: str = ""  # unique name in the scene; default: `name` (made unique)
    pose: Pose | None = None  # fixed pose of the object frame O in W; None: random placement


@dataclass
class Workspace:
    """Where objects may be placed at random, in W (m, degrees)."""

    x: list[float] = field(default_factory=lambda: [0.38, 0.60])
    y: list[float] = field(default_factory=lambda: [-0.16, 0.16])
    yaw_deg: list[float] = field(default_factory=lambda: [-180.0, 180.0])


@dataclass
class RandomPlacement:
    seed: int = 0
    workspace: Workspace = field(default_factory=Workspace)
    allow_overlap: bool = False  # True: objects may land on one another (stacked, then settle)
    gap: float = 0.01  # m kept between footprints when overlap is not allowed


@dataclass
class WristCamera:
    enabled: bool = True
    width: int = 640
    height: int = 480
    fov_y_deg: float = 42.0
    fps: float = 10.0
    z_near: float = 0.07
    z_far: float = 2.0
    label: bool = False  # also render the label image (simulation only; costs time)


@dataclass
class Scenario:
    arm: str = "panda"  # panda | gen3
    objects: list[ObjectPlacement] = field(default_factory=list)
    placement: RandomPlacement = field(default_factory=RandomPlacement)
    table: TableConfig = field(default_factory=TableConfig)
    camera: WristCamera = field(default_factory=WristCamera)
    time_step: float = 0.002  # s, the plant's discrete step
    control_period: float = 0.01  # s, differential IK and Cartesian command rate
    initial_q: list[float] = field(default_factory=list)  # arm joints; empty: the home pose
    contact_model: str = "hydroelastic_with_fallback"
    visualization_period: float = 0.05  # s between meshcat updates


def _type_name(tp) -> str:
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(tp, getattr(tp, "__name__", str(tp)))


def check_fields(data, cls, path: str = "") -> None:
    """Walks parsed YAML against a dataclass schema; raises ScenarioError naming the field.

    pydrake's yaml_load_typed reports type errors without the field's name, so this runs
    first and says where the problem is and what would be accepted.
    """
    hints = typing.get_type_hints(cls)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path or 'scenario'} must be a mapping of fields, got {data!r}",
                            f"write it as 'field: value' lines; fields: {', '.join(hints)}")
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in hints:
            raise ScenarioError(
                f"unknown field '{where}'",
                f"check the spelling; {cls.__name__} fields are: {', '.join(hints)}",
            )
        _check_value(value, hints[key], where)


def _check_value(value, tp, where: str) -> None:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return
        tp = next(a for a in args if a is not type(None))
        origin, args = typing.get_origin(tp), typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        check_fields(value, tp, where)
    elif origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"field '{where}' must be a list, got {value!r}", "write it as [a, b, ...] or as '- item' lines")
        for i, item in enumerate(value):
            _check_value(item, args[0], f"{where}[{i}]")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"field '{where}' must be a number, got {value!r}", f"set {where} to a number")
    elif tp in (int, str, bool):
        if not isinstance(value, tp) or (tp is int and isinstance(value, bool)):
            raise ScenarioError(f"field '{where}' must be {_type_name(tp)}, got {value!r}", f"set {where} to {_type_name(tp)}")


def load_scenario(path: str | Path | None = None, text: str | None = None) -> Scenario:
    """A Scenario from a YAML file (or text); validated."""
    from pydrake.common.yaml import yaml_load, yaml_load_typed

    source = str(path) if path is not None else "<scenario text>"
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise ScenarioError(
                f"scenario file {path} does not exist",
                "give the path of a YAML scenario, e.g. diagrams/panda_tabletop.yaml",
            )
        text = path.read_text()
    try:
        raw = yaml_load(data=text or "{}")
    except Exception as err:  # PyYAML's errors have no common public base here
        first = str(err).strip().splitlines()[0]
        raise ScenarioError(f"{source} is not valid YAML ({first})", "fix the YAML syntax: indentation, colons, brackets") from err
    try:
        check_fields(raw or {}, Scenario)
        scenario = yaml_load_typed(schema=Scenario, data=text or "{}")
    except ScenarioError as err:
        raise ScenarioError(f"{source}: {err.problem}", err.fix) from err
    except (RuntimeError, ValueError, TypeError, AssertionError) as err:
        raise ScenarioError(
            f"{source}: malformed scenario: {str(err).strip().splitlines()[0]}",
            "compare the file with diagrams/panda_tabletop.yaml",
        ) from err
    validate(scenario, source)
    return scenario


def validate(scenario: Scenario, source: str = "scenario") -> None:
    """Checks what the types alone cannot: known arm, existing models, sane numbers."""
    from graspdiagram.station.arms import ARMS
    from graspdiagram.station.objects import object_model_path

    if scenario.arm not in ARMS:
        raise ScenarioError(
            f"{source}: unknown arm '{scenario.arm}' (field 'arm')",
            f"set arm to one of: {', '.join(sorted(ARMS))}",
        )
    for i, obj in enumerate(scenario.objects):
        if not obj.name:
            raise ScenarioError(f"{source}: objects[{i}] has no name", "set objects[i].name to a shipped object or a model path")
        try:
            object_model_path(obj.name)
        except GraspDiagramError as err:
            raise ScenarioError(f"{source}: objects[{i}].name: {err.problem}", err.fix) from err
    if scenario.initial_q and len(scenario.initial_q) != 7:
        raise ScenarioError(
            f"{source}: initial_q has {len(scenario.initial_q)} values (field 'initial_q')",
            "give 7 joint angles in radians, or leave it empty for the home pose",
        )
    for name in ("time_step", "control_period", "visualization_period"):
        if getattr(scenario, name) <= 0:
            raise ScenarioError(f"{source}: {name} must be positive", f"set {name} to a positive number of seconds")
    if scenario.camera.fps <= 0 or scenario.camera.width <= 0 or scenario.camera.height <= 0:
        raise ScenarioError(f"{source}: camera fps, width and height must be positive", "fix the camera section")
    ws = scenario.placement.workspace
    for axis in ("x", "y", "yaw_deg"):
        lo_hi = getattr(ws, axis)
        if len(lo_hi) != 2 or lo_hi[0] > lo_hi[1]:
            raise ScenarioError(
                f"{source}: placement.workspace.{axis} must be [low, high]",
                f"write e.g. {axis}: [{lo_hi[0] if lo_hi else 0}, {lo_hi[-1] if lo_hi else 1}] with low <= high",
            )


def model_of_instance(scenario: Scenario, instance: str) -> str:
    """The model (name or path) behind an object instance name of resolve_placements."""
    for name, model, _ in resolve_placements(scenario):
        if name == instance:
            return model
    raise ScenarioError(
        f"no object instance '{instance}' in the scenario",
        "use one of: " + ", ".join(name for name, _, _ in resolve_placements(scenario)),
    )


def resolve_placements(scenario: Scenario) -> list[tuple]:
    """(instance name, model, X_WO RigidTransform) for every object: fixed poses as given, the rest drawn from
    the placement seed. Deterministic for a given scenario."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from graspdiagram.station.objects import object_info

    rng = np.random.default_rng(scenario.placement.seed)
    ws = scenario.placement.workspace
    placed: list[tuple[np.ndarray, float, float]] = []  # (xy, radius, top z)
    out = []
    used_names: dict[str, int] = {}
    for obj in scenario.objects:
        info = object_info(obj.name)
        base = obj.instance or info.name
        count = used_names.get(base, 0)
        used_names[base] = count + 1
        instance = base if count == 0 else f"{base}_{count}"
        radius, height = info.card.footprint_radius, info.card.height
        if obj.pose is not None:
            X = obj.pose.to_rigid_transform()
            placed.append((X.translation()[:2], radius, X.translation()[2] + height))
            out.append((instance, obj.name, X))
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
        out.append((instance, obj.name, X))
    return out
