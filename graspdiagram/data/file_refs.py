"""Finding the files a model names: mesh URIs (relative, file://, package://, model://) and
texture names written on other systems (backslashes, another letter case)."""

from __future__ import annotations

import os
import re
from pathlib import Path

from graspdiagram.errors import ModelFileError

_SCHEME = re.compile(r"^(package|model)://([^/]+)/(.*)$")


def find_file(base: Path, name: str) -> Path | None:
    """The file `name` (relative to base, or absolute) names, allowing Windows separators and a
    different letter case (models made on Windows or macOS); None if there is none."""
    rel = Path(name.replace("\\", "/"))
    if (base / rel).is_file():
        return _normal(base / rel)
    here = Path(rel.anchor) if rel.is_absolute() else Path(base)
    for part in rel.parts[1:] if rel.is_absolute() else rel.parts:
        if part == "..":
            here = here.parent
            continue
        step = here / part
        if not step.exists():
            if not here.is_dir():
                return None
            match = sorted(p for p in here.iterdir() if p.name.lower() == part.lower())
            if not match:
                return None
            step = match[0]
        here = step
    return _normal(here) if here.is_file() else None


def _normal(path: Path) -> Path:
    """The path without "." and ".." parts (one spelling per file, for the copy's layout)."""
    return Path(os.path.normpath(path))


def resolve_uri(uri: str, model: Path) -> tuple[Path, bool]:
    """(the file a mesh URI in `model` names, whether it needed a package or model lookup that
    Drake's parser would not do). The file need not exist. package://NAME/... and model://NAME/...
    resolve to a folder NAME above the model (or beside a folder above it), or a folder above
    whose package.xml is named NAME; anything else raises ModelFileError."""
    uri = uri.strip()
    if uri.startswith("file://"):
        return _normal(Path(uri[len("file://"):])), False
    match = _SCHEME.match(uri)
    if match is None:
        path = Path(uri.replace("\\", "/"))
        return _normal(path if path.is_absolute() else model.parent / path), False
    scheme, name, rest = match.groups()
    for folder in Path(model).resolve().parents:
        if folder.name == name or _package_name(folder) == name:
            return _normal(folder / rest), True
        if (folder / name).is_dir():
            return _normal(folder / name / rest), True
    raise ModelFileError(f"{model}: the mesh URI {uri} names the {scheme} '{name}', which is no folder above or "
                         "beside the model",
                         f"keep the model inside its {scheme} folder '{name}', or give the mesh a relative path")


def _package_name(folder: Path) -> str | None:
    manifest = folder / "package.xml"
    if not manifest.is_file():
        return None
    found = re.search(r"<name>\s*([^<\s]+)\s*</name>", manifest.read_text(errors="replace"))
    return found.group(1) if found else None
