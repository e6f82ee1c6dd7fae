"""An OBJ's material library rewritten for Drake's renderer: diffuse maps (map_Kd, the only
map it reads) that are missing, unreadable or unusable on the mesh are dropped, and images
that are not 8-bit PNG are replaced by 8-bit PNG copies (see textures.py)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from graspdiagram.data.file_refs import find_file
from graspdiagram.data.prep_notes import Note
from graspdiagram.data.textures import renderable_texture

# map options and how many values each takes (the file name follows them)
_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-boost": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3,
                "-texres": 1, "-clamp": 1, "-bm": 1, "-imfchan": 1, "-type": 1, "-cc": 1}


@dataclass
class CleanMtl:
    text: str | None  # the rewritten library, or None when it is fine as it is
    materials: set[str]
    images: dict[Path, bytes | Path] = field(default_factory=dict)  # source-side path -> PNG bytes or file to copy
    notes: list[Note] = field(default_factory=list)
    sources: list[Path] = field(default_factory=list)  # every file read (for the cache's staleness check)


def clean_mtl(path: Path, label: str, textured: bool, shown) -> CleanMtl:
    """`textured`: the mesh has texture coordinates on every face (Drake omits the image
    otherwise, with a warning); `shown(path)` is how a file is named in notes."""
    lines = Path(path).read_text(errors="replace").splitlines()
    out: list[str | None] = list(lines)
    result = CleanMtl(text=None, materials=set())
    for k, line in enumerate(lines):
        tokens = line.split()
        if not tokens:
            continue
        if tokens[0] == "newmtl":
            result.materials.add(line.strip()[len("newmtl"):].strip())
        elif tokens[0] == "map_Kd":
            prefix, name = _split_map(line)
            image = find_file(Path(path).parent, name)
            result.sources.append(image or Path(path).parent / name)
            if not textured:
                out[k] = None
                result.notes.append(Note("ignored", f"the texture {name} of {label}, whose faces lack texture "
                                                    "coordinates"))
            elif image is None:
                out[k] = None
                result.notes.append(Note("ignored", f"the missing texture image {name} (named in {shown(path)})"))
            else:
                out[k] = _use_image(image, prefix, Path(path).parent, result, shown)
    if out != lines:
        result.text = "\n".join(ln for ln in out if ln is not None) + "\n"
    return result


def _use_image(image: Path, prefix: str, mtl_dir: Path, result: CleanMtl, shown) -> str | None:
    """The map_Kd line for an existing image, recording the image to write; None to drop it."""
    target, content, note = renderable_texture(image, shown)
    if note is not None:
        result.notes.append(note)
    if target is None:
        return None
    result.images[target] = content
    return prefix + os.path.relpath(target, mtl_dir).replace(os.sep, "/")


def _split_map(line: str) -> tuple[str, str]:
    """('map_Kd -s 1 1 1 ', 'file name') of a map line; the name may hold spaces."""
    tokens = line.split()
    i = 1
    while i < len(tokens) - 1 and tokens[i] in _MAP_OPTIONS:
        i += 1 + _MAP_OPTIONS[tokens[i]]
    return " ".join(tokens[:i]) + " ", " ".join(tokens[i:])
