"""Finding object model files in a folder: every URDF / SDFormat file, and loose OBJ meshes,
each named as one image class (a folder such as pybullet_data/random_urdfs or models/objects)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from graspdiagram.errors import ModelFileError

DESCRIBED_SUFFIXES = (".urdf", ".sdf")  # files that describe a model (and name its meshes)
MODEL_SUFFIXES = (*DESCRIBED_SUFFIXES, ".obj")


@dataclass
class ModelSource:
    """One model file and the class name its images get."""

    name: str  # class name in the output
    path: Path  # the URDF / SDF / OBJ file


def discover_models(root: Path) -> list[ModelSource]:
    """Every URDF/SDF under root, plus loose OBJs (ones in folders holding no URDF/SDF).

    Class names are file stems, made unique with the parent folder when stems repeat.
    """
    root = Path(root)
    if not root.is_dir():
        raise ModelFileError(f"model folder {root} does not exist",
                             "pass --models a folder of .urdf, .sdf or .obj files")
    described = [p for p in sorted(root.rglob("*")) if p.suffix.lower() in DESCRIBED_SUFFIXES]
    described_dirs = {p.parent for p in described}
    loose = [p for p in sorted(root.rglob("*.obj")) if p.parent not in described_dirs]
    files = [p for p in described + loose if not any(part.startswith(".") for part in p.relative_to(root).parts)]
    if not files:
        raise ModelFileError(f"no .urdf, .sdf or .obj files under {root}",
                             "point --models at a folder that holds object model files")
    stems: dict[str, int] = {}
    for p in files:
        stems[p.stem] = stems.get(p.stem, 0) + 1
    out = []
    for p in files:
        name = p.stem if stems[p.stem] == 1 else f"{p.parent.name}_{p.stem}"
        out.append(ModelSource(_safe_name(name), p))
    names = [m.name for m in out]
    if len(set(names)) != len(names):
        raise ModelFileError(f"model names under {root} collide after renaming",
                             "give the model files distinct names")
    return out


def _safe_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "model"
