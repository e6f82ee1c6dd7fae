"""Typed scenarios: which arm, which objects where, the table, and Drake's own configs.

A Scenario holds Drake's config structs as they are, as Drake's hardware_sim example does:
`plant_config` (MultibodyPlantConfig), `simulator_config` (SimulatorConfig), `cameras`
(CameraConfig by name; "wrist" is the arm's wrist camera, its X_PB relative to the arm's camera
mount frame) and `visualization` (VisualizationConfig). graspdiagram's own dataclasses hold only
what Drake has no struct for: the arm, the objects and their placement, the table, the control
period and the initial joint positions. Loaded with pydrake's yaml_load_typed; every field has a
default, so a scenario file names only what it changes. See diagrams/*.yaml.

Which arm and object names exist is checked where the station is built (graspdiagram.station).
"""


import collections.abc
import copy
import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load, yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.sensors import CameraConfig
from pydrake.visualization import VisualizationConfig

from graspdiagram.errors import ScenarioError

WRIST_CAMERA = "wrist"  # the cameras entry whose images are the station's image ports
RENDERER_NAME = "vtk"
RENDERER_CLASS = "RenderEngineVtk"  # the one renderer that runs headless here


@dataclass
class Pose:
    """A pose in W: position (m) and roll-pitch-yaw (degrees)."""

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def to_rigid_transform(self) -> RigidTransform:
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
class TableConfig:
    """A box table whose top is the plane z = 0."""

    size: list[float] = field(default_factory=lambda: [1.4, 1.2, 0.05])
    center_xy: list[float] = field(default_factory=lambda: [0.4, 0.0])
    rgba: list[float] = field(default_factory=lambda: [0.62, 0.55, 0.47, 1.0])
    friction: float = 0.8


def default_plant_config() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(
        time_step=0.002,
        contact_model="hydroelastic_with_fallback",
        discrete_contact_approximation="lagged",
    )


def default_wrist_camera() -> CameraConfig:
    """A RealSense D435-like colour + depth camera at the arm's camera mount frame."""
    return CameraConfig(
        name=WRIST_CAMERA,
        width=640,
        height=480,
        focal=CameraConfig.FovDegrees(y=42.0),
        fps=10.0,
        clipping_near=0.01,
        z_near=0.07,
        z_far=2.0,
        renderer_name=RENDERER_NAME,
        renderer_class=RENDERER_CLASS,
        rgb=True,
        depth=True,
        label=False,  # True also renders the label image (simulation only; costs time)
    )


def default_visualization() -> VisualizationConfig:
    """Meshcat shows the illustration geometry at 20 Hz; proximity, contacts and inertia are
    off (each costs time in a real-time run; turn them on in the scenario)."""
    return VisualizationConfig(
        publish_period=0.05,
        publish_proximity=False,
        publish_contacts=False,
        publish_inertia=False,
        enable_meshcat_creation=False,
    )


@dataclass
class HardwareChannels:
    """LCM channel names of the hardware station; "" takes the arm's default (Panda: the
    drake-franka-driver names PANDA_COMMAND / PANDA_STATUS / PANDA_HAND_COMMAND /
    PANDA_HAND_STATUS; Gen3: KINOVA_GEN3_COMMAND / KINOVA_GEN3_STATUS / ROBOTIQ_2F85_COMMAND /
    ROBOTIQ_2F85_STATUS). Camera NAME's lcmt_image_array arrives on camera_prefix + NAME."""

    arm_command: str = ""
    arm_status: str = ""
    gripper_command: str = ""
    gripper_status: str = ""
    camera_prefix: str = "DRAKE_RGBD_CAMERA_IMAGES_"  # Drake's own camera channel names


@dataclass
class HardwareLimits:
    """What the hardware station clamps its joint targets to, whatever the commands ask."""

    joint_margin: float = 0.02  # rad kept inside each joint's position limits
    joint_velocity_fraction: float = 0.8  # of each joint's velocity limit
    workspace_x: list[float] = field(default_factory=lambda: [0.15, 0.85])  # box for G in W (m)
    workspace_y: list[float] = field(default_factory=lambda: [-0.5, 0.5])
    workspace_z: list[float] = field(default_factory=lambda: [0.0, 0.75])


@dataclass
class HardwareConfig:
    """The hardware station (make_station(..., hardware=True)) and the hardware-simulating
    peer (graspdiagram hwsim): the LCM bus, channels, freshness rules and limits.

    Message stamps (utime) are wall-clock microseconds, as drake-franka-driver's; the arm's
    status counts as stale when older than status_age_limit by this computer's clock (the
    peers' clocks must agree to a few ms: one host, or chrony/PTP). Camera frames count by
    their arrival. `clock` and `time_scale` choose that clock (station/hardware/clock.py).
    """

    lcm_url: str = ""  # "" = DrakeLcm's default, udpm://239.255.76.67:7667?ttl=0
    channels: HardwareChannels = field(default_factory=HardwareChannels)
    command_expiry: float = 0.1  # s: the driver's --expire_sec (hwsim drops older commands)
    status_age_limit: float = 0.05  # s: older arm status -> hold and a fault
    gripper_status_age_limit: float = 0.5  # s (the Franka Hand driver publishes at 10 Hz)
    camera_age_limit: float = 0.5  # s since the last camera frame arrived
    check_period: float = 0.005  # s between freshness checks
    limits: HardwareLimits = field(default_factory=HardwareLimits)
    camera_mount: Pose | None = None  # calibrated X_GC: wrist camera C in grasp frame G; None: the model's
    # What stamps and judges freshness: "wall" (a real arm; hwsim in its own process) or
    # "simulation" (hwsim and the hardware diagram in ONE simulator: the simulated time).
    clock: str = "wall"
    # Rehearsal seconds per wall second. A real arm is 1.0 (its driver keeps the wall clock); a
    # rehearsal against hwsim on a loaded machine may slow both sides down (e.g. 0.25): hwsim
    # and the diagram are paced at this fraction of real time and every limit above counts
    # rehearsal seconds, so the real limits hold. hwsim and the diagram must read the same value.
    time_scale: float = 1.0
    # s: a two-process rehearsal raises every freshness limit to at least this (0: the real
    # limits). An explicit choice for real time on a loaded machine; hwsim's report records it.
    rehearsal_age_floor: float = 0.0


@dataclass
class Scenario:
    arm: str = "panda"  # panda | gen3
    objects: list[ObjectPlacement] = field(default_factory=list)
    placement: RandomPlacement = field(default_factory=RandomPlacement)
    table: TableConfig = field(default_factory=TableConfig)
    plant_config: MultibodyPlantConfig = field(default_factory=default_plant_config)
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig)
    cameras: dict[str, CameraConfig] = field(default_factory=lambda: {WRIST_CAMERA: default_wrist_camera()})
    visualization: VisualizationConfig = field(default_factory=default_visualization)
    control_period: float = 0.01  # s, differential IK and Cartesian command rate
    initial_q: list[float] = field(default_factory=list)  # arm joints; empty: the home pose
    hardware: HardwareConfig = field(default_factory=HardwareConfig)  # hardware=True and hwsim

    @property
    def wrist_camera(self) -> CameraConfig | None:
        """The wrist camera's config (None: the station's image ports give blank images)."""
        return self.cameras.get(WRIST_CAMERA)


def without_cameras(scenario: Scenario) -> Scenario:
    """The same scenario with no camera rendering (image ports stay, blank)."""
    return dataclasses.replace(scenario, cameras={})


def camera_named(scenario: Scenario, name: str) -> CameraConfig:
    """A copy of the scenario's camera `name` whose config name is its key."""
    config = copy.copy(scenario.cameras[name])
    config.name = name
    return config


# -- checking parsed YAML against the schema, naming the field ------------------------------

_TYPE_NAMES = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}


def _type_name(tp) -> str:
    return _TYPE_NAMES.get(tp, getattr(tp, "__name__", str(tp)))


def schema_fields(cls) -> dict[str, typing.Any] | None:
    """Field name -> type of a dataclass or of a Drake config struct (its __fields__)."""
    if dataclasses.is_dataclass(cls):
        return typing.get_type_hints(cls)
    fields = getattr(cls, "__fields__", None)
    if isinstance(fields, (tuple, list)) and all(hasattr(f, "name") and hasattr(f, "type") for f in fields):
        return {f.name: f.type for f in fields}
    return None


def check_fields(data, cls, path: str = "") -> None:
    """Walks parsed YAML against a schema (dataclasses and Drake's config structs); raises
    ScenarioError naming the field.

    pydrake's yaml_load_typed reports unknown fields and bad values without the field's path,
    so this runs first and says where the problem is and what would be accepted.
    """
    hints = schema_fields(cls)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path or 'scenario'} must be a mapping of fields, got {data!r}",
                            f"write it as 'field: value' lines; fields: {', '.join(hints)}")
    for key, value in data.items():
        if key == "_tag":  # a YAML tag such as !FovDegrees, checked by _check_union
            continue
        where = f"{path}.{key}" if path else str(key)
        if key not in hints:
            raise ScenarioError(
                f"unknown field '{where}'",
                f"check the spelling; {cls.__name__} fields are: {', '.join(hints)}",
            )
        _check_value(value, hints[key], where)


def _check_union(value, args, where: str) -> None:
    if value is None and type(None) in args:
        return
    options = [a for a in args if a is not type(None)]
    if len(options) == 1:
        _check_value(value, options[0], where)
        return
    tag = value.get("_tag") if isinstance(value, dict) else None
    if tag is not None:
        named = [a for a in options if getattr(a, "__name__", "") == tag.lstrip("!")]
        if not named:
            tags = ", ".join("!" + a.__name__ for a in options if schema_fields(a) is not None)
            raise ScenarioError(f"field '{where}' has the unknown tag {tag}", f"use one of: {tags}")
        _check_value(value, named[0], where)
        return
    if isinstance(value, dict):  # untagged: YAML's first alternative
        _check_value(value, options[0], where)
        return
    if isinstance(value, list):  # a sequence can only be one of the sequence alternatives
        options = [a for a in options if a is np.ndarray or typing.get_origin(a) is list] or options
    else:
        options = [a for a in options if a in _TYPE_NAMES] or options
    errors = []
    for option in options:
        try:
            _check_value(value, option, where)
            return
        except ScenarioError as err:
            errors.append(err)
    raise errors[0]


def _check_value(value, tp, where: str) -> None:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        _check_union(value, args, where)
    elif schema_fields(tp) is not None:
        check_fields(value, tp, where)
    elif origin is list or tp is np.ndarray:
        if not isinstance(value, list):
            raise ScenarioError(f"field '{where}' must be a list, got {value!r}", "write it as [a, b, ...] or as '- item' lines")
        item_type = args[0] if args else float
        for i, item in enumerate(value):
            _check_value(item, item_type, f"{where}[{i}]")
    elif isinstance(origin, type) and issubclass(origin, collections.abc.Mapping):
        if not isinstance(value, dict):
            raise ScenarioError(f"field '{where}' must be a mapping, got {value!r}", "write it as 'name: {...}' lines")
        for key, item in value.items():
            _check_value(item, args[1], f"{where}.{key}")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"field '{where}' must be a number, got {value!r}", f"set {where} to a number")
    elif tp in (int, str, bool):
        if not isinstance(value, tp) or (tp is int and isinstance(value, bool)):
            raise ScenarioError(f"field '{where}' must be {_type_name(tp)}, got {value!r}", f"set {where} to {_type_name(tp)}")


# -- loading --------------------------------------------------------------------------------

def load_scenario(path: str | Path | None = None, text: str | None = None) -> Scenario:
    """A Scenario from a YAML file (or text); validated."""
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


def scenario_from(path: str | Path | None, arm: str | None = None) -> Scenario:
    """The scenario in the YAML file `path` (the default Scenario without one), its arm
    replaced by `arm` where given."""
    scenario = load_scenario(path) if path is not None else Scenario()
    return dataclasses.replace(scenario, arm=arm) if arm else scenario


def validate(scenario: Scenario, source: str = "scenario") -> None:
    """Checks what the types alone cannot: sane numbers and lengths."""
    if scenario.initial_q and len(scenario.initial_q) != 7:
        raise ScenarioError(
            f"{source}: initial_q has {len(scenario.initial_q)} values (field 'initial_q')",
            "give 7 joint angles in radians, or leave it empty for the home pose",
        )
    for i, obj in enumerate(scenario.objects):
        if not obj.name:
            raise ScenarioError(f"{source}: objects[{i}] has no name", "set objects[i].name to a shipped object or a model path")
    for name, value in (("plant_config.time_step", scenario.plant_config.time_step),
                        ("control_period", scenario.control_period),
                        ("visualization.publish_period", scenario.visualization.publish_period)):
        if value <= 0:
            raise ScenarioError(f"{source}: {name} must be positive", f"set {name} to a positive number of seconds")
    for name, camera in scenario.cameras.items():
        if camera.fps <= 0 or camera.width <= 0 or camera.height <= 0:
            raise ScenarioError(f"{source}: cameras.{name}: fps, width and height must be positive",
                                f"fix cameras.{name}.fps / width / height")
        if not 0 < camera.clipping_near < camera.clipping_far or not 0 < camera.z_near < camera.z_far:
            raise ScenarioError(f"{source}: cameras.{name}: clipping and depth ranges must be 0 < near < far",
                                f"fix cameras.{name}.clipping_near/clipping_far and z_near/z_far")
    hw = scenario.hardware
    for name in ("command_expiry", "status_age_limit", "gripper_status_age_limit", "camera_age_limit", "check_period"):
        if getattr(hw, name) <= 0:
            raise ScenarioError(f"{source}: hardware.{name} must be positive", f"set hardware.{name} to a positive number of seconds")
    for axis in ("workspace_x", "workspace_y", "workspace_z"):
        lo_hi = getattr(hw.limits, axis)
        if len(lo_hi) != 2 or lo_hi[0] >= lo_hi[1]:
            raise ScenarioError(f"{source}: hardware.limits.{axis} must be [low, high]",
                                f"write hardware.limits.{axis} as [low, high] in metres with low < high")
    if not 0 < hw.limits.joint_velocity_fraction <= 1:
        raise ScenarioError(f"{source}: hardware.limits.joint_velocity_fraction must be in (0, 1]",
                            "set it to a fraction of the joints' velocity limits, e.g. 0.8")
    ws = scenario.placement.workspace
    for axis in ("x", "y", "yaw_deg"):
        lo_hi = getattr(ws, axis)
        if len(lo_hi) != 2 or lo_hi[0] > lo_hi[1]:
            raise ScenarioError(
                f"{source}: placement.workspace.{axis} must be [low, high]",
                f"write e.g. {axis}: [{lo_hi[0] if lo_hi else 0}, {lo_hi[-1] if lo_hi else 1}] with low <= high",
            )
