"""A user's object model (URDF / SDFormat with its meshes, or a loose OBJ) copied into the
user's cache in a form Drake parses, simulates and renders quietly, with a list of what was
changed or ignored on the way, for one warning line per model instead of pages of VTK output.

The copy mirrors the files the model uses (description, meshes, material libraries, diffuse
textures, object.yaml card) under one folder, so relative references keep working; the
cleaning itself is in model_xml (descriptions), obj_clean and mtl_clean (meshes), textures and
stl. A manifest written last records the source files' sizes and times: a later call reuses
the copy while they are unchanged.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from graspdiagram.atomic import replacing, write_bytes, write_json, write_text
from graspdiagram.data.file_refs import find_file, resolve_uri
from graspdiagram.data.meshes import box_inertia
from graspdiagram.data.model_xml import DEFAULT_MASS, Description, MeshUse
from graspdiagram.data.mtl_clean import CleanMtl, clean_mtl
from graspdiagram.data.obj_clean import clean_obj, material_libraries
from graspdiagram.data.prep_notes import Note, warning_line
from graspdiagram.data.stl import read_stl, triangles_as_obj
from graspdiagram.data.textures import renderable_texture
from graspdiagram.errors import ModelFileError

PREP_VERSION = 1  # bump when the cleaning changes: older copies are then rebuilt
RENDERED_MESHES = (".obj", ".gltf")  # what RenderEngineVtk shows (it warns about and skips the rest)
COLLISION_MESHES = (".obj", ".gltf", ".vtk")  # what Drake's convex hulls read


@dataclass
class PreparedModel:
    source: Path
    path: Path  # the loadable copy
    name: str
    notes: list[Note] = field(default_factory=list)

    def warning(self) -> str | None:
        """The one warning line for this model, or None when it needed no change."""
        return warning_line(self.name, self.notes)


def prepared_models_dir() -> Path:
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return cache / "graspdiagram" / "prepared_models"


def prepare_model(path: str | Path, name: str | None = None, cache: Path | None = None) -> PreparedModel:
    """The quiet, loadable copy of a .urdf, .sdf or loose .obj model (see the module docstring).
    `name` (default: its file stem) names the model in warnings and the copy's file, whose stem
    is the object's name where no object.yaml gives one (discover_models' names tell apart
    models whose files share a stem, such as many model.sdf)."""
    source = Path(path).expanduser().resolve()
    if not source.is_file():
        raise ModelFileError(f"object model file {source} does not exist", "pass an existing .urdf, .sdf or .obj file")
    if source.suffix.lower() not in (".urdf", ".sdf", ".obj"):
        raise ModelFileError(f"{source} is not a .urdf, .sdf or .obj model", "pass a URDF, SDFormat or OBJ file")
    name = name or source.stem
    key = hashlib.sha1(f"{source}\0{name}".encode()).hexdigest()[:12]
    folder = (cache or prepared_models_dir()) / f"{re.sub(r'[^A-Za-z0-9_.-]+', '_', source.stem)}-{key}"
    cached = _cached(folder / "prepared.json", source, name)
    if cached is not None:
        return cached
    build = _Build(source, name)
    build.run()
    root = Path(os.path.commonpath([str(p.parent) for p in [*build.writes, build.model]]))
    for virtual, content in build.writes.items():
        _write(folder / "files" / virtual.relative_to(root), content)
    model = folder / "files" / build.model.relative_to(root)
    write_json(folder / "prepared.json", {  # last: its presence means the copy is complete
        "version": PREP_VERSION, "source": str(source), "name": name, "model": str(model.relative_to(folder)),
        "notes": [[n.action, n.what] for n in build.notes],
        "files": {str(p): _stamp(p) for p in sorted(build.sources)}})
    return PreparedModel(source, model, name, build.notes)


def _cached(manifest: Path, source: Path, name: str) -> PreparedModel | None:
    try:
        record = json.loads(manifest.read_text())
    except (OSError, ValueError):
        return None
    model = manifest.parent / record.get("model", "")
    if record.get("version") != PREP_VERSION or not model.is_file():
        return None
    if any(_stamp(Path(p)) != stamp for p, stamp in record.get("files", {}).items()):
        return None
    return PreparedModel(source, model, name, [Note(a, w) for a, w in record.get("notes", [])])


def _stamp(path: Path) -> list[int] | None:
    """What tells a changed source file: size and modification time (None: missing)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def _write(dst: Path, content: str | bytes | Path) -> None:
    if isinstance(content, str):
        write_text(dst, content)
    elif isinstance(content, bytes):
        write_bytes(dst, content)
    else:
        with replacing(dst) as tmp:
            shutil.copyfile(content, tmp)


class _Build:
    """Collects the copy's files by their would-be source paths ("virtual" paths: a converted
    texture sits beside its original), so references between them are relative paths that hold
    once the lot is mirrored into the cache."""

    def __init__(self, source: Path, name: str):
        self.source, self.name = source, name
        self.writes: dict[Path, str | bytes | Path] = {}
        self.sources: set[Path] = {source}
        self.notes: list[Note] = []
        self.model = source
        self._meshes: dict[Path, Path] = {}  # source mesh -> its virtual path in the copy
        self._bounds: dict[Path, np.ndarray] = {}  # virtual mesh -> (2, 3) vertex bounds

    def shown(self, path: Path) -> str:
        """A file as the user knows it: relative to the model's folder."""
        return os.path.relpath(path, self.source.parent)

    def run(self) -> None:
        if self.source.suffix.lower() == ".obj":
            self._wrap_loose_obj()
        else:
            self._description()
        card = self.source.parent / "object.yaml"
        self.sources.add(card)
        if card.is_file():
            self.writes[card] = card

    def _description(self) -> None:
        desc = Description(self.source)
        self.notes += desc.drop_unread_elements()
        for name, set_name in desc.textures():
            set_name(self._texture(name))
        self.notes += desc.drop_undefined_materials()
        dropped = []
        for use in desc.meshes():
            target = self._mesh_of(use)
            if target is None:
                if use.role == "collision":
                    raise ModelFileError(
                        f"{self.source}: its collision mesh {use.uri} is of a kind Drake cannot load",
                        "convert it to .obj (Blender, MeshLab or trimesh do), or use a primitive collision shape")
                dropped.append(use.uri)
                desc.remove(use)
                self.notes.append(Note("ignored", f"the visual mesh {use.uri} (the renderer shows .obj and .gltf only)"))
                continue
            desc.set_uri(use, os.path.relpath(target, self.source.parent).replace(os.sep, "/"))
        if dropped and desc.visual_count() == 0:
            raise ModelFileError(f"{self.source}: none of its visual meshes can be rendered ({', '.join(dropped)})",
                                 "convert them to .obj (Blender, MeshLab or trimesh do)")
        self.notes += desc.fix_inertias(self._size_of)
        self.model = self.source.with_name(self.name + self.source.suffix)
        self.writes[self.model] = desc.text() if desc.changed else self.source

    def _texture(self, name: str) -> str | None:
        """What a description's texture reference should say in the copy (None: drop it)."""
        path, _ = resolve_uri(name, self.source)
        image = find_file(self.source.parent, str(path))
        self.sources.add(image or path)
        if image is None:
            self.notes.append(Note("ignored", f"the missing texture image {name}"))
            return None
        target, content, note = renderable_texture(image, self.shown)
        self.notes += [note] if note is not None else []
        if target is None:
            return None
        self.writes[target] = content
        return os.path.relpath(target, self.source.parent).replace(os.sep, "/")

    def _mesh_of(self, use: MeshUse) -> Path | None:
        """The virtual path of the usable mesh `use` names (None: none the renderer/parser reads)."""
        path, looked_up = resolve_uri(use.uri, self.source)
        if looked_up:
            self.notes.append(Note("resolved", "package:// and model:// mesh URIs to relative paths"))
        found = find_file(self.source.parent, str(path))
        self.sources.add(found or path)
        if found is None:
            raise ModelFileError(f"{self.source}: its {use.role} mesh {use.uri} does not exist",
                                 "put the mesh file where the model names it, or correct the name")
        target = self._mesh(found)
        allowed = RENDERED_MESHES if use.role == "visual" else COLLISION_MESHES
        return target if target is not None and target.suffix.lower() in allowed else None

    def _mesh(self, found: Path) -> Path:
        """The virtual path of the mesh file `found` in the copy (an STL's OBJ conversion);
        the caller refuses kinds Drake does not read, by the suffix."""
        if found not in self._meshes:
            suffix = found.suffix.lower()
            if suffix == ".obj":
                self._meshes[found] = self._obj(found)
            elif suffix == ".stl":
                triangles = read_stl(found)
                target = found.with_name(found.name + ".obj")
                self.writes[target] = triangles_as_obj(triangles, found.name)
                corners = triangles.reshape(-1, 3)
                self._bounds[target] = np.array([corners.min(axis=0), corners.max(axis=0)])
                self.notes.append(Note("converted", f"the STL mesh {self.shown(found)} to OBJ (the renderer shows no STL)"))
                self._meshes[found] = target
            else:
                if suffix in (".gltf", ".vtk"):
                    self._copy_with_buffers(found)
                self._meshes[found] = found
        return self._meshes[found]

    def _obj(self, obj: Path) -> Path:
        text = obj.read_text(errors="replace")
        libraries: dict[str, str | None] = {}
        cleaned: dict[str, tuple[Path, Path, CleanMtl]] = {}  # name -> (source, virtual, result)
        for lib in material_libraries(text):
            found = find_file(obj.parent, lib)
            self.sources.add(found or obj.parent / lib)
            if found is not None:
                cleaned[lib] = (found, found, clean_mtl(found, self.shown(obj), True, self.shown))
        materials = {m for _, _, r in cleaned.values() for m in r.materials}
        libraries = {lib: None for lib in material_libraries(text)}
        libraries.update({lib: lib for lib in cleaned})
        result = clean_obj(text, self.shown(obj), libraries, materials)
        if not result.complete_uvs:  # Drake omits a texture (with a warning) from such a mesh
            for lib, (found, _, textured) in list(cleaned.items()):
                plain = clean_mtl(found, self.shown(obj), False, self.shown)
                if (plain.text or None) != (textured.text or None):
                    virtual = found.with_name(f"{found.stem}.untextured.mtl")
                    cleaned[lib] = (found, virtual, plain)
                    libraries[lib] = os.path.relpath(virtual, obj.parent).replace(os.sep, "/")
            result = clean_obj(text, self.shown(obj), libraries, materials)
        for found, virtual, r in cleaned.values():
            self.writes[virtual] = r.text if r.text is not None else found
            self.writes.update(r.images)
            self.sources.update(r.sources)
            self.notes += r.notes
        self.notes += result.notes
        self.writes[obj] = result.text if result.text is not None else obj
        self._bounds[obj] = result.bounds
        return obj

    def _copy_with_buffers(self, mesh: Path) -> None:
        """A glTF with the buffers and images its JSON names (a .vtk is whole)."""
        self.writes[mesh] = mesh
        if mesh.suffix.lower() != ".gltf":
            return
        try:
            doc = json.loads(mesh.read_text(errors="replace"))
        except ValueError:
            return  # Drake's parser reports it
        for item in doc.get("buffers", []) + doc.get("images", []):
            uri = item.get("uri", "")
            if uri and not uri.startswith("data:"):
                dep = find_file(mesh.parent, uri)
                self.sources.add(dep or mesh.parent / uri)
                if dep is not None:
                    self.writes[dep] = dep

    def _size_of(self, use: MeshUse) -> np.ndarray | None:
        path, _ = resolve_uri(use.uri, self.source)  # by now the URI names the virtual mesh
        bounds = self._bounds.get(path)
        return None if bounds is None else bounds[1] - bounds[0]

    def _wrap_loose_obj(self) -> None:
        """A one-link SDFormat model of a bare mesh: it is seen, it rests on its convex hull,
        and it weighs DEFAULT_MASS with a solid box's inertia about its bounding box's centre."""
        mesh = self._obj(self.source)
        bounds = self._bounds[mesh]
        centre, size = bounds.mean(axis=0), np.maximum(bounds[1] - bounds[0], 1e-3)
        ixx, iyy, izz = box_inertia(DEFAULT_MASS, size)
        self.model = self.source.with_name(f"{self.name}.sdf")
        uri = self.source.name
        self.writes[self.model] = (
            '<?xml version="1.0"?>\n<sdf version="1.9">\n'
            f'<model name="{self.name}"><link name="{self.name}">\n'
            f'<inertial><pose>{centre[0]:.6g} {centre[1]:.6g} {centre[2]:.6g} 0 0 0</pose><mass>{DEFAULT_MASS:g}</mass>'
            f'<inertia><ixx>{ixx:.6g}</ixx><iyy>{iyy:.6g}</iyy><izz>{izz:.6g}</izz>'
            '<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>\n'
            f'<visual name="visual"><geometry><mesh><uri>{uri}</uri></mesh></geometry></visual>\n'
            f'<collision name="collision"><geometry><mesh><uri>{uri}</uri></mesh></geometry></collision>\n'
            '</link></model>\n</sdf>\n')
        self.notes.append(Note("made", f"a one-link model of the loose mesh ({DEFAULT_MASS:g} kg, a solid box's "
                                       "inertia, its convex hull for contact)"))
