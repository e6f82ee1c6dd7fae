"""Triangle meshes for procedural objects: primitives with normals and UVs, and an OBJ writer.

Drake's RenderEngineVtk needs OBJ files with normals (it refuses ones without) and, for
textures, UVs; every builder here fills both. Meshes are closed and wound outward (checked by
the signed volume), so they render correctly from any side.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspdiagram.atomic import write_text


@dataclass
class TriMesh:
    vertices: np.ndarray  # (N, 3) metres
    normals: np.ndarray  # (N, 3) unit
    uvs: np.ndarray  # (N, 2) in [0, 1]
    faces: np.ndarray  # (M, 3) int, counter-clockwise seen from outside

    def transformed(self, R: np.ndarray, t: np.ndarray) -> "TriMesh":
        R = np.asarray(R, float)
        return TriMesh(self.vertices @ R.T + np.asarray(t, float), self.normals @ R.T,
                       self.uvs.copy(), self.faces.copy())

    def scaled(self, s: np.ndarray) -> "TriMesh":
        """Anisotropic scale; normals follow the inverse transpose."""
        s = np.asarray(s, float) * np.ones(3)
        n = self.normals / s
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        return TriMesh(self.vertices * s, n, self.uvs.copy(), self.faces.copy())

    def signed_volume(self) -> float:
        a, b, c = (self.vertices[self.faces[:, i]] for i in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    @staticmethod
    def concat(meshes: list["TriMesh"]) -> "TriMesh":
        offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
        return TriMesh(
            np.concatenate([m.vertices for m in meshes]),
            np.concatenate([m.normals for m in meshes]),
            np.concatenate([m.uvs for m in meshes]),
            np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]),
        )


def _outward(mesh: TriMesh) -> TriMesh:
    """Flips winding and normals of a closed mesh that came out inside-out."""
    if mesh.signed_volume() < 0:
        return TriMesh(mesh.vertices, -mesh.normals, mesh.uvs, mesh.faces[:, ::-1].copy())
    return mesh


def grid_surface(points: np.ndarray, wrap_u: bool, wrap_v: bool = False) -> TriMesh:
    """A quad grid surface P[i, j] (u along axis 0, v along axis 1) as triangles.

    With wrap_u (wrap_v), the last column (row) duplicates the first: it carries its own UVs
    but shares the normal. Rows whose points all coincide (poles) share one normal. Normals
    are area-weighted face normals averaged over those shared vertices, so a profile corner
    given as two rows at the same place stays sharp.
    """
    nu, nv = points.shape[:2]
    verts = points.reshape(-1, 3)
    ii, jj = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    uvs = np.stack([ii / (nu - 1), jj / (nv - 1)], axis=-1).reshape(-1, 2)
    a = (ii[:-1, :-1] * nv + jj[:-1, :-1]).ravel()
    b = a + nv
    c = b + 1
    d = a + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    # Which vertices share a normal.
    ci = ii % (nu - 1) if wrap_u else ii.copy()
    cj = jj % (nv - 1) if wrap_v else jj.copy()
    pole = np.ptp(points, axis=0).max(axis=-1) < 1e-9  # (nv,) rows that collapse to a point
    ci[:, pole] = 0
    canon = (ci * nv + cj).ravel()
    p0, p1, p2 = (verts[faces[:, k]] for k in range(3))
    fn = np.cross(p1 - p0, p2 - p0)  # length = 2 x area: area weighting for free
    acc = np.zeros((nu * nv, 3))
    for k in range(3):
        np.add.at(acc, canon[faces[:, k]], fn)
    normals = acc[canon]
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 1e-15, normals / np.maximum(length, 1e-15), [0.0, 0.0, 1.0])
    # Drop triangles collapsed at the poles (zero area); they add nothing.
    keep = np.linalg.norm(fn, axis=1) > 1e-15
    return _outward(TriMesh(verts.copy(), normals, uvs, faces[keep]))


def lathe(profile_r: np.ndarray, profile_z: np.ndarray, segments: int = 40) -> TriMesh:
    """Surface of revolution about +Z of a profile from bottom to top.

    A closed solid needs r = 0 at both ends; repeat a (r, z) point to make a sharp rim.
    """
    r = np.asarray(profile_r, float)
    z = np.asarray(profile_z, float)
    th = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    pts = np.stack(
        [r[None, :] * np.cos(th)[:, None], r[None, :] * np.sin(th)[:, None],
         np.broadcast_to(z[None, :], (segments + 1, len(z)))], axis=-1)
    return grid_surface(pts, wrap_u=True)


def cylinder(radius: float, height: float, segments: int = 40) -> TriMesh:
    h = height / 2
    return lathe([0, radius, radius, radius, radius, 0], [-h, -h, -h, h, h, h], segments)


def frustum(r_bottom: float, r_top: float, height: float, segments: int = 40) -> TriMesh:
    """A cone (r_top = 0) or truncated cone, centred at its mid-height."""
    h = height / 2
    if r_top <= 1e-6:
        return lathe([0, r_bottom, r_bottom, 0], [-h, -h, -h, h], segments)
    return lathe([0, r_bottom, r_bottom, r_top, r_top, 0], [-h, -h, -h, h, h, h], segments)


def capsule(radius: float, length: float, segments: int = 32, rings: int = 8) -> TriMesh:
    """Cylinder of `length` between two hemispheres, along Z."""
    a = np.linspace(-np.pi / 2, 0, rings + 1)
    r = np.concatenate([radius * np.cos(a), radius * np.cos(a[::-1])])
    z = np.concatenate([radius * np.sin(a) - length / 2, -radius * np.sin(a[::-1]) + length / 2])
    r[0] = r[-1] = 0.0
    return lathe(r, z, segments)


def superellipsoid(ax: float, ay: float, az: float, e1: float, e2: float,
                   nu: int = 40, nv: int = 24) -> TriMesh:
    """|x/ax|^(2/e2) + |y/ay|^(2/e2))^(e2/e1) + |z/az|^(2/e1) = 1: spheres (1, 1), rounded
    boxes (small e), cylinders-ish (e1 small, e2 = 1), octahedra (2, 2)."""
    def spow(x, e):
        return np.sign(x) * np.abs(x) ** e

    u = np.linspace(-np.pi, np.pi, nu + 1)
    v = np.linspace(-np.pi / 2, np.pi / 2, nv + 1)
    U, V = np.meshgrid(u, v, indexing="ij")
    cv, sv = spow(np.cos(V), e1), spow(np.sin(V), e1)
    pts = np.stack([ax * cv * spow(np.cos(U), e2), ay * cv * spow(np.sin(U), e2), az * sv], -1)
    pts[:, 0] = [0, 0, -az]
    pts[:, -1] = [0, 0, az]
    return grid_surface(pts, wrap_u=True)


def sphere(radius: float, nu: int = 36, nv: int = 20) -> TriMesh:
    return superellipsoid(radius, radius, radius, 1.0, 1.0, nu, nv)


def torus(major: float, minor: float, nu: int = 48, nv: int = 20) -> TriMesh:
    """Ring about +Z: tube radius `minor` at distance `major` from the axis."""
    u = np.linspace(0, 2 * np.pi, nu + 1)
    v = np.linspace(0, 2 * np.pi, nv + 1)
    U, V = np.meshgrid(u, v, indexing="ij")
    rr = major + minor * np.cos(V)
    pts = np.stack([rr * np.cos(U), rr * np.sin(U), minor * np.sin(V)], -1)
    return grid_surface(pts, wrap_u=True, wrap_v=True)


def box(sx: float, sy: float, sz: float) -> TriMesh:
    """Axis-aligned box centred at the origin, flat-shaded, one UV square per face."""
    h = np.array([sx, sy, sz]) / 2
    verts, normals, uvs, faces = [], [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            a1, a2 = [k for k in range(3) if k != axis]
            # Walk the face counter-clockwise seen from outside: e1 x e2 must point along n.
            e1, e2 = np.eye(3)[a1], np.eye(3)[a2]
            if np.dot(np.cross(e1, e2), n) < 0:
                a1, a2 = a2, a1
            base = len(verts)
            for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis] = sign * h[axis]
                p[a1] = s1 * h[a1]
                p[a2] = s2 * h[a2]
                verts.append(p)
                normals.append(n)
                uvs.append([(s1 + 1) / 2, (s2 + 1) / 2])
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return _outward(TriMesh(np.array(verts), np.array(normals), np.array(uvs), np.array(faces)))


def prism(polygon_xy: np.ndarray, height: float, smooth_sides: bool = False) -> TriMesh:
    """Extrusion along Z of a polygon that is star-shaped about the origin (fan-triangulated
    caps), counter-clockwise. Sides are flat-shaded unless `smooth_sides`."""
    p = np.asarray(polygon_xy, float)
    k = len(p)
    h = height / 2
    parts = []
    if smooth_sides:
        ring = np.concatenate([p, p[:1]])
        pts = np.stack([np.stack([ring[:, 0], ring[:, 1], np.full(k + 1, z)], -1)
                        for z in (-h, h)], axis=1)
        parts.append(grid_surface(pts, wrap_u=True))
    else:
        perim = np.concatenate([[0], np.cumsum(np.linalg.norm(np.roll(p, -1, 0) - p, axis=1))])
        perim /= perim[-1]
        for i in range(k):
            a, b = p[i], p[(i + 1) % k]
            quad = np.array([[a[0], a[1], -h], [b[0], b[1], -h], [b[0], b[1], h], [a[0], a[1], h]])
            n = np.cross(quad[1] - quad[0], quad[3] - quad[0])
            n /= max(np.linalg.norm(n), 1e-12)
            uv = np.array([[perim[i], 0], [perim[i + 1], 0], [perim[i + 1], 1], [perim[i], 1]])
            parts.append(TriMesh(quad, np.tile(n, (4, 1)), uv, np.array([[0, 1, 2], [0, 2, 3]])))
    span = np.abs(p).max() * 2 + 1e-12
    for z, sign in ((-h, -1.0), (h, 1.0)):
        ring = np.concatenate([[[0.0, 0.0]], p])
        verts = np.column_stack([ring, np.full(k + 1, z)])
        fan = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])
        if sign < 0:
            fan = fan[:, ::-1]
        parts.append(TriMesh(verts, np.tile([0.0, 0.0, sign], (k + 1, 1)), ring / span + 0.5, fan))
    return _outward(TriMesh.concat(parts))


def star_surface(radius_fn, nu: int = 48, nv: int = 28) -> TriMesh:
    """Closed surface r(d) * d over the unit directions d (a star-shaped solid: stones, fruit,
    soap, toys); radius_fn maps directions (..., 3) to positive radii (...)."""
    u = np.linspace(-np.pi, np.pi, nu + 1)
    v = np.linspace(-np.pi / 2, np.pi / 2, nv + 1)
    U, V = np.meshgrid(u, v, indexing="ij")
    d = np.stack([np.cos(V) * np.cos(U), np.cos(V) * np.sin(U), np.sin(V)], -1)
    d[:, 0] = [0.0, 0.0, -1.0]  # exact poles, so grid_surface shares their normal
    d[:, -1] = [0.0, 0.0, 1.0]
    return grid_surface(d * np.asarray(radius_fn(d))[..., None], wrap_u=True)


def subdivided(mesh: TriMesh, max_edge: float, max_faces: int = 30000) -> TriMesh:
    """Uniform midpoint subdivision (each triangle into four) until no edge is longer than
    `max_edge` or another level would pass `max_faces`, so that a warp can bend flat faces.
    Normals and UVs are interpolated; every triangle is split alike, so shared edges get the
    same midpoints (no cracks)."""
    m = mesh
    while 4 * len(m.faces) <= max_faces:
        tri = m.vertices[m.faces]
        if np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=-1).max() <= max_edge:
            break
        a, b, c = m.faces[:, 0], m.faces[:, 1], m.faces[:, 2]
        n_v, n_f = len(m.vertices), len(m.faces)
        mids = [(a, b), (b, c), (c, a)]
        verts = [m.vertices] + [(m.vertices[i] + m.vertices[j]) / 2 for i, j in mids]
        norms = [m.normals] + [m.normals[i] + m.normals[j] for i, j in mids]
        uvs = [m.uvs] + [(m.uvs[i] + m.uvs[j]) / 2 for i, j in mids]
        ab, bc, ca = (n_v + k * n_f + np.arange(n_f) for k in range(3))
        faces = np.concatenate([np.stack(f, 1) for f in
                                ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
        normals = np.concatenate(norms)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        m = TriMesh(np.concatenate(verts), normals, np.concatenate(uvs), faces)
    return m


def warped(mesh: TriMesh, fn, eps: float = 1e-6) -> TriMesh:
    """The mesh under a smooth, orientation-keeping map fn: (N, 3) -> (N, 3). Normals follow
    the map's inverse-transpose Jacobian (central differences), so sharp edges stay sharp."""
    v = mesh.vertices
    jac = np.stack([(fn(v + eps * e) - fn(v - eps * e)) / (2 * eps) for e in np.eye(3)], axis=-1)
    if (np.linalg.det(jac) <= 0).any():
        raise ValueError("warp folds the mesh (Jacobian determinant <= 0)")
    n = np.linalg.solve(np.transpose(jac, (0, 2, 1)), mesh.normals[..., None])[..., 0]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return TriMesh(fn(v), n, mesh.uvs.copy(), mesh.faces.copy())


def write_obj(path: Path, mesh: TriMesh, material: str, kd: tuple[float, float, float],
              texture: str | None = None) -> None:
    """Writes PATH.obj and PATH.mtl (same stem) atomically; `texture` is a PNG file name
    beside them (its colours replace kd)."""
    path = Path(path)
    mtl_name = path.with_suffix(".mtl").name
    lines = [f"mtllib {mtl_name}", f"o {material}"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in mesh.normals]
    lines += [f"vt {u:.5f} {v:.5f}" for u, v in mesh.uvs]
    lines.append(f"usemtl {material}")
    f = mesh.faces + 1
    lines += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in f]
    mtl = [f"newmtl {material}", "Ka 0.1 0.1 0.1", "Ks 0.25 0.25 0.25", "Ns 30", "d 1", "illum 2"]
    if texture:
        mtl += ["Kd 1 1 1", f"map_Kd {texture}"]
    else:
        mtl.append("Kd {:.4f} {:.4f} {:.4f}".format(*kd))
    write_text(path.with_suffix(".mtl"), "\n".join(mtl) + "\n")
    write_text(path, "\n".join(lines) + "\n")


def add_obj_normals(src: Path, dst: Path) -> None:
    """Copies an OBJ, adding flat per-face normals (Drake refuses OBJs without normals).

    Keeps every other line (materials, groups, UVs) and each face's UV index.
    """
    lines = Path(src).read_text(errors="replace").splitlines()
    verts = _obj_vertices(lines)
    out, normals = [], []
    for ln in lines:
        if ln.startswith("vn "):
            continue
        if not ln.startswith("f "):
            out.append(ln)
            continue
        refs = [t.split("/") for t in ln.split()[1:]]
        idx = [int(r[0]) for r in refs]
        idx0 = [i - 1 if i > 0 else len(verts) + i for i in idx]
        p = verts[idx0[:3]]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        norm = np.linalg.norm(n)
        normals.append(n / norm if norm > 0 else np.array([0.0, 0.0, 1.0]))
        k = len(normals)
        toks = []
        for r, i in zip(refs, idx):
            vt = r[1] if len(r) > 1 else ""
            toks.append(f"{i}/{vt}/{k}")
        out.append("f " + " ".join(toks))
    # Normals first: some OBJ readers resolve an index only against what they have read.
    out = [f"vn {n[0]:.6f} {n[1]:.6f} {n[2]:.6f}" for n in normals] + out
    write_text(Path(dst), "\n".join(out) + "\n")


def _obj_vertices(lines: list[str]) -> np.ndarray:
    """(n, 3) vertex positions of an OBJ's lines."""
    return np.array([[float(x) for x in ln.split()[1:4]] for ln in lines if ln.startswith("v ")])


def obj_extent(path: Path, scale: np.ndarray = np.ones(3)) -> np.ndarray:
    """The (3,) size of an OBJ's vertex bounding box, times `scale`."""
    verts = _obj_vertices(Path(path).read_text(errors="replace").splitlines())
    return (verts.max(axis=0) - verts.min(axis=0)) * np.asarray(scale, float)


def box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    """(ixx, iyy, izz) of a solid box of `mass` and `size`, about its centre."""
    x, y, z = np.asarray(size, float) ** 2
    return mass / 12.0 * np.array([y + z, x + z, x + y])


def is_physical_inertia(ixx: float, iyy: float, izz: float) -> bool:
    """Positive principal moments that satisfy the triangle inequality (Drake simulates no other)."""
    return min(ixx, iyy, izz) > 0 and ixx + iyy >= izz and iyy + izz >= ixx and ixx + izz >= iyy
