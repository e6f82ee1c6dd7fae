"""STL meshes as OBJ text: Drake's renderer ignores STL visuals (the object is invisible) and
its convex hulls refuse STL collisions, while both read OBJ."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np

from graspdiagram.errors import ModelFileError

_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_VERTEX = re.compile(rf"vertex\s+({_FLOAT})\s+({_FLOAT})\s+({_FLOAT})")


def read_stl(path: Path) -> np.ndarray:
    """(n, 3, 3) triangle corners of a binary or ASCII STL file."""
    data = Path(path).read_bytes()
    if len(data) >= 84:
        (count,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * count:  # binary: the header's count fits the file exactly
            rows = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("p", "<f4", (3, 3)), ("a", "<u2")]),
                                 count=count, offset=84)
            return rows["p"].astype(float)
    corners = np.array(_VERTEX.findall(data.decode("ascii", errors="replace")), float)
    if len(corners) == 0 or len(corners) % 3:
        raise ModelFileError(f"{path} is not a readable STL file", "re-export the mesh as STL or OBJ")
    return corners.reshape(-1, 3, 3)


def triangles_as_obj(triangles: np.ndarray, title: str) -> str:
    """(n, 3, 3) triangles as OBJ text with flat face normals (STL files' own are often zero)."""
    tri = np.asarray(triangles, float)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.maximum(length, 1e-300), [0.0, 0.0, 1.0])
    lines = [f"# {title} as OBJ"]
    lines += [f"v {x:.7g} {y:.7g} {z:.7g}" for x, y, z in tri.reshape(-1, 3)]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in n]
    lines += [f"f {3 * k + 1}//{k + 1} {3 * k + 2}//{k + 1} {3 * k + 3}//{k + 1}" for k in range(len(tri))]
    return "\n".join(lines) + "\n"
