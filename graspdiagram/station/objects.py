"""The catalogue of graspable objects: shipped ones in models/objects, or any model file.

A shipped object is a folder models/objects/<name>/ holding <name>.sdf (one free body named
<name>, frame O at the centre of its footprint on the table, +Z up) and object.yaml (description
and a reference grasp). A user's own object is any .sdf/.urdf path; it has no reference grasp
unless an object.yaml sits beside it.
"""


import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from graspdiagram.errors import ModelFileError
from graspdiagram.paths import models_dir

MODEL_SUFFIXES = (".sdf", ".urdf")


@dataclass
class ReferenceGraspCard:
    xyz: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw: float = 0.0
    width: float = 0.0


@dataclass
class ObjectCard:
    """The typed contents of object.yaml."""

    name: str = ""
    description: str = ""
    mass: float = 0.0
    look_alike: str = "none"
    tags: list[str] = dataclasses.field(default_factory=list)
    footprint_radius: float = 0.06  # m, circle about O holding the outline (placement)
    height: float = 0.1  # m
    reference_grasp: ReferenceGraspCard | None = None


@dataclass(frozen=True)
class ObjectInfo:
    name: str
    model_path: Path
    card: ObjectCard

    def X_OG_reference(self) -> np.ndarray | None:
        """The reference top-down grasp frame G in O (4x4), or None without a card grasp."""
        grasp = self.card.reference_grasp
        if grasp is None:
            return None
        return top_down_grasp(np.asarray(grasp.xyz, float), grasp.yaw)


def top_down_grasp(p_OG: np.ndarray, yaw: float) -> np.ndarray:
    """G at p_OG approaching straight down (+Z_G = -Z_O), closing axis at `yaw` from +Y_O."""
    c, s = math.cos(yaw), math.sin(yaw)
    y_G = np.array([-s, c, 0.0])
    z_G = np.array([0.0, 0.0, -1.0])
    X = np.eye(4)
    X[:3, :3] = np.column_stack([np.cross(y_G, z_G), y_G, z_G])
    X[:3, 3] = p_OG
    return X


def objects_dir() -> Path:
    return models_dir() / "objects"


def object_names() -> list[str]:
    """Names of the shipped objects, sorted."""
    root = objects_dir()
    return sorted(p.name for p in root.iterdir() if (p / f"{p.name}.sdf").is_file())


def object_model_path(name_or_path: str | Path) -> Path:
    """A shipped object's SDF by name, or a user's model file by path."""
    text = str(name_or_path)
    candidate = Path(text).expanduser()
    if candidate.suffix.lower() in MODEL_SUFFIXES:
        if not candidate.is_file():
            raise ModelFileError(
                f"object model file {candidate} does not exist",
                "give the path of an existing .sdf or .urdf file, or a shipped object name: "
                + ", ".join(object_names()),
            )
        return candidate.resolve()
    shipped = objects_dir() / text / f"{text}.sdf"
    if not shipped.is_file():
        raise ModelFileError(
            f"unknown object '{text}'",
            "use a shipped object name (" + ", ".join(object_names()) + ") or the path of your "
            "own .sdf/.urdf model",
        )
    return shipped


@lru_cache(maxsize=None)
def _load_card(path: Path) -> ObjectCard:
    from pydrake.common.yaml import yaml_load_typed

    try:
        return yaml_load_typed(schema=ObjectCard, filename=str(path))
    except RuntimeError as err:
        raise ModelFileError(
            f"object card {path} is malformed: {err}",
            "fix the YAML (fields: name, description, mass, look_alike, tags, reference_grasp) "
            "or regenerate it with models/objects/generate_objects.py",
        ) from err


def object_info(name_or_path: str | Path) -> ObjectInfo:
    path = object_model_path(name_or_path)
    card_path = path.parent / "object.yaml"
    card = _load_card(card_path) if card_path.is_file() else ObjectCard(name=path.stem)
    return ObjectInfo(name=card.name or path.stem, model_path=path, card=card)
