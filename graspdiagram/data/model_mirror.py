"""A copy of a model folder that Drake's parser and renderer load as is: a symlink tree with
<collision> elements dropped from URDF/SDF (rendering needs none, and unsupported collision
meshes would stop the parser), normals added to OBJs that lack them (Drake refuses those),
and bare OBJ meshes wrapped in one-link SDFormat models."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from graspdiagram.atomic import write_text
from graspdiagram.data.meshes import add_obj_normals
from graspdiagram.data.model_files import ModelSource


def mirror_models(root: Path, models: list[ModelSource], dest: Path) -> list[ModelSource]:
    """The loadable copy (see the module docstring) of the folders of root holding `models`, in
    dest; returns the models with their paths in dest."""
    root, dest = Path(root).resolve(), Path(dest)
    # Mirror only the top-level folders that hold the chosen models (all of root for models
    # lying directly in it): meshes are found beside or below their model, or in its package.
    tops = {Path(m.path).resolve().relative_to(root).parts[0] for m in models}
    if any((root / t).is_file() for t in tops):
        sources = root.rglob("*")
    else:
        sources = (p for t in sorted(tops) for p in (root / t).rglob("*"))
    for src in sources:
        if src.is_dir() or any(part.startswith(".") for part in src.relative_to(root).parts):
            continue
        dst = dest / src.relative_to(root)
        dst.parent.mkdir(parents=True, exist_ok=True)
        suffix = src.suffix.lower()
        if suffix == ".obj" and not _obj_has_normals(src):
            add_obj_normals(src, dst)
        elif suffix in (".urdf", ".sdf"):
            _write_without_collisions(src, dst)
        else:
            os.symlink(src, dst)
    out = []
    for m in models:
        p = dest / Path(m.path).resolve().relative_to(root)
        if p.suffix.lower() == ".obj":  # wrap a bare mesh in a one-link SDFormat model
            sdf = p.with_name(f".{p.stem}.wrap.sdf")
            write_text(sdf, (
                '<?xml version="1.0"?>\n<sdf version="1.9"><model name="{0}"><link name="body">'
                '<visual name="v"><geometry><mesh><uri>{1}</uri></mesh></geometry></visual>'
                "</link></model></sdf>\n").format(m.name, p.name))
            p = sdf
        out.append(ModelSource(m.name, p))
    return out


def _obj_has_normals(path: Path) -> bool:
    with open(path, "rb") as fh:
        return any(line.startswith(b"vn ") for line in fh)


def _write_without_collisions(src: Path, dst: Path) -> None:
    try:
        # Keep the file's own namespace prefixes: Drake reads its extensions by the literal
        # prefix ("drake:capsule"), and ElementTree would otherwise write them as "ns0:".
        for _, (prefix, uri) in ET.iterparse(src, events=("start-ns",)):
            try:
                ET.register_namespace(prefix, uri)
            except ValueError:  # a reserved prefix (ns0, ...): ElementTree's own names do
                pass
        tree = ET.parse(src)
    except ET.ParseError:
        os.symlink(src, dst)  # let Drake's parser report the problem
        return
    for parent in tree.iter():
        for child in list(parent):
            if child.tag == "collision":
                parent.remove(child)
    tree.write(dst, encoding="utf-8", xml_declaration=True)
