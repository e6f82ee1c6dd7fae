"""An OBJ mesh rewritten so that Drake loads and renders it without complaint.

Drake refuses OBJs whose faces lack normals (all or some), and tinyobj warns about material
libraries it cannot find and `usemtl` names no library defines. The rewrite adds flat normals
to the faces that have none, drops dangling `mtllib` / `usemtl` lines, and keeps only u, v of
3-component texture coordinates; everything else is kept line for line.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graspdiagram.data.prep_notes import Note
from graspdiagram.errors import ModelFileError


@dataclass
class CleanObj:
    text: str | None  # the rewritten OBJ, or None when the file is fine as it is
    notes: list[Note] = field(default_factory=list)
    complete_uvs: bool = True  # every face has texture coordinates (Drake drops textures otherwise)
    bounds: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))  # vertex bounding box (min, max)


def material_libraries(text: str) -> list[str]:
    """The .mtl file names an OBJ's `mtllib` lines give, in order."""
    names: list[str] = []
    for line in text.splitlines():
        tokens = line.split()
        if tokens and tokens[0] == "mtllib":
            names += [n for n in tokens[1:] if n not in names]
    return names


def clean_obj(text: str, label: str, libraries: dict[str, str | None], materials: set[str]) -> CleanObj:
    """`libraries` maps each mtllib name to the name to write (None: the file is missing, drop
    it); `materials` are the material names the kept libraries define. `label` names the file
    in notes and errors."""
    lines = text.splitlines()
    out: list[str | None] = list(lines)
    notes: list[Note] = []
    verts: list[list[float]] = []
    counts = {"vt": 0, "vn": 0}
    faces: list[tuple[int, list[tuple[int, int, int]]]] = []  # (line, [(v, vt, vn) 1-based, 0: none])
    dropped_degenerate = 0
    for k, line in enumerate(lines):
        tokens = line.split()
        if not tokens:
            continue
        key = tokens[0]
        if key == "v":
            point = [_number(x) for x in tokens[1:4]]
            if len(point) < 3 or None in point:
                raise ModelFileError(f"{label} line {k + 1}: bad vertex '{line.strip()}'", "repair or re-export the mesh")
            verts.append(point)
        elif key == "vt":
            counts["vt"] += 1
            if len(tokens) > 3:  # u v w: VTK's 2D textures use only u, v
                out[k] = "vt " + " ".join(tokens[1:3])
                if _number(tokens[3]) != 0.0:  # w = 0 is what 2D coordinates mean anyway: no news
                    notes.append(Note("ignored", f"3-component texture coordinates in {label} (kept u, v)"))
        elif key == "vn":
            counts["vn"] += 1
        elif key == "f":
            if len(tokens) < 4:
                out[k] = None
                dropped_degenerate += 1
                continue
            faces.append((k, [_corner(t, len(verts), counts, label, k) for t in tokens[1:]]))
        elif key == "mtllib":
            kept = [libraries[n] for n in tokens[1:] if libraries.get(n)]
            for n in tokens[1:]:
                if libraries.get(n) is None:
                    notes.append(Note("ignored", f"the missing material file {n}"))
            out[k] = "mtllib " + " ".join(kept) if kept else None
        elif key == "usemtl":
            name = line.strip()[len("usemtl"):].strip()
            if name not in materials:
                out[k] = None
                # A missing library already explains its materials.
                if all(v is not None for v in libraries.values()):
                    notes.append(Note("ignored", f"the material '{name}' that no .mtl file of {label} defines"))
    if not verts or not faces:
        raise ModelFileError(f"{label} holds no faces", "re-export the mesh with its triangles (an OBJ with v and f lines)")
    _check_ranges(faces, len(verts), counts, label)
    if dropped_degenerate:
        notes.append(Note("ignored", f"{dropped_degenerate} faces of fewer than 3 corners in {label}"))
    points = np.array(verts)
    lacking = [i for i, (_, refs) in enumerate(faces) if any(c[2] == 0 for c in refs)]
    if lacking:
        _add_normals(out, faces, lacking, points)
        which = "" if len(lacking) == len(faces) else f" the {len(lacking)} faces of"
        notes.append(Note("added", f"normals to{which} {label}"))
    changed = out != lines
    return CleanObj(
        text="\n".join(ln for ln in out if ln is not None) + "\n" if changed else None,
        notes=notes,
        complete_uvs=all(c[1] for _, refs in faces for c in refs),
        bounds=np.array([points.min(axis=0), points.max(axis=0)]),
    )


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _corner(token: str, n_v: int, counts: dict[str, int], label: str, line: int) -> tuple[int, int, int]:
    """A face corner 'v', 'v/vt', 'v//vn' or 'v/vt/vn' as absolute 1-based indices (0: none);
    negative indices count back from the elements read so far."""
    parts = token.split("/")
    try:
        raw = [int(p) if p else 0 for p in parts[:3]] + [0] * (3 - len(parts[:3]))
    except ValueError:
        raise ModelFileError(f"{label} line {line + 1}: bad face corner '{token}'",
                             "re-export the mesh (face corners are v, v/vt, v//vn or v/vt/vn)") from None
    sizes = (n_v, counts["vt"], counts["vn"])
    return tuple(i + size + 1 if i < 0 else i for i, size in zip(raw, sizes))  # type: ignore[return-value]


def _check_ranges(faces, n_v: int, counts: dict[str, int], label: str) -> None:
    limits = (n_v, counts["vt"], counts["vn"])
    for line, refs in faces:
        for corner in refs:
            for what, index, limit in zip(("vertex", "texture coordinate", "normal"), corner, limits):
                if index < 0 or index > limit or (what == "vertex" and index == 0):
                    raise ModelFileError(f"{label} line {line + 1}: a face refers to {what} {index} of {limit}",
                                         "repair or re-export the mesh")


def _add_normals(out: list[str | None], faces, lacking: list[int], points: np.ndarray) -> None:
    """Flat normals (polygon area vectors, so a quad or n-gon gets its own plane's) for the
    faces in `lacking`; they go first in the file, so existing normal indices shift by their
    count and every face is written with absolute indices."""
    k = len(lacking)
    normals = np.zeros((k, 3))
    for row, i in enumerate(lacking):
        p = points[[c[0] - 1 for c in faces[i][1]]]
        normals[row] = np.cross(p[1:-1] - p[0], p[2:] - p[0]).sum(axis=0)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 0, normals / np.maximum(length, 1e-300), [0.0, 0.0, 1.0])
    new_index = {i: row + 1 for row, i in enumerate(lacking)}
    for i, (line, refs) in enumerate(faces):
        corners = [(v, vt, new_index[i] if i in new_index else vn + k) for v, vt, vn in refs]
        out[line] = "f " + " ".join(f"{v}/{vt or ''}/{vn}" for v, vt, vn in corners)
    out.insert(0, "\n".join(f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in normals))
