"""Procedural object classes for training the CP-CVV matcher (FSS-1000 cannot be had offline).

A class is ONE object identity: a shape family (box, cylinder, cone, sphere, torus, capsule,
lathe bottle, prism, L/T/cross, tool = handle + head, mug, dumbbell, multi-part assembly and,
from version 3, organic blob) with its own proportions, part count, colours and textures; from
version 3 a share of the classes of every family is also bent, tapered or twisted. Only the
view changes between a class's images (pose, distance, lighting, background: see render.py),
so two images of one class show the same object, as FSS-1000's do.

Each class is written as an SDFormat model (one link, one OBJ + MTL (+ PNG texture) per part)
under ROOT/_models/<class>/, then rendered like any other model folder. Everything derives
from (generator version, seed, class index); add a version whenever output changes, and keep
the older ones: shipped weights name the version their data came from.
"""

from __future__ import annotations

import colorsys
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from graspdiagram.atomic import write_bytes, write_text
from graspdiagram.data import meshes as M
from graspdiagram.data.meshes import TriMesh

# 2: box faces on the y axis were wound inward in 1. The default: the shipped weights' data.
# 3: adds the blob family and smooth warps (bend, taper, twist) of WARP_SHARE of all classes.
#    Weights trained on it measured no better (models/cpcvv/README.md), so it is an option.
GENERATOR_VERSIONS = (2, 3)
GENERATOR_VERSION = 2
WARP_SHARE = 0.35
TEXTURE_PX = 128


@dataclass
class Material:
    kind: str  # solid, stripes, checker, dots, noise, gradient, bands
    colors: list[tuple[float, float, float]]  # RGB in [0, 1]
    params: dict = field(default_factory=dict)


@dataclass
class Part:
    name: str
    mesh: TriMesh
    material: Material


@dataclass
class ClassSpec:
    name: str
    family: str
    index: int
    parts: list[Part]
    params: dict = field(default_factory=dict)  # family parameters, for the manifest
    version: int = GENERATOR_VERSION  # of the generator that made it


# ----------------------------------------------------------------------------- colours


def random_color(rng: np.random.Generator) -> tuple[float, float, float]:
    """Mostly saturated colours, some pastels, some greys/near-black/near-white."""
    kind = rng.random()
    if kind < 0.12:
        v = rng.uniform(0.12, 0.95)
        return (v, v, v)
    h = rng.random()
    s = rng.uniform(0.35, 1.0) if kind < 0.8 else rng.uniform(0.1, 0.35)
    v = rng.uniform(0.3, 1.0)
    return tuple(float(c) for c in colorsys.hsv_to_rgb(h, s, v))


def random_material(rng: np.random.Generator, solid_prob: float = 0.5) -> Material:
    c0 = random_color(rng)
    if rng.random() < solid_prob:
        return Material("solid", [c0])
    c1 = random_color(rng)
    kind = str(rng.choice(["stripes", "checker", "dots", "noise", "gradient", "bands"]))
    params = {
        "count": int(rng.integers(2, 9)),
        "angle": float(rng.uniform(0, np.pi)),
        "width": float(rng.uniform(0.25, 0.6)),
        "seed": int(rng.integers(0, 2**31)),
    }
    return Material(kind, [c0, c1], params)


def texture_image(mat: Material, px: int = TEXTURE_PX) -> np.ndarray:
    """The material as an (px, px, 3) uint8 RGB texture (UVs span [0, 1])."""
    y, x = np.mgrid[0:px, 0:px] / px
    p = mat.params
    c0, c1 = (np.array(c, float) for c in (mat.colors + mat.colors)[:2])
    n = p.get("count", 4)
    a = p.get("angle", 0.0)
    w = p.get("width", 0.5)
    t = x * np.cos(a) + y * np.sin(a)
    if mat.kind == "stripes":
        alpha = ((t * n) % 1.0) < w
    elif mat.kind == "checker":
        alpha = ((np.floor(x * n) + np.floor(y * n)) % 2) == 0
    elif mat.kind == "dots":
        fx, fy = (x * n) % 1.0 - 0.5, (y * n) % 1.0 - 0.5
        alpha = fx**2 + fy**2 < (0.45 * w) ** 2
    elif mat.kind == "noise":
        g = np.random.default_rng(p.get("seed", 0))
        coarse = g.random((n + 2, n + 2))

        alpha = cv2.resize(coarse, (px, px), interpolation=cv2.INTER_CUBIC)
        alpha = np.clip((alpha - alpha.min()) / max(np.ptp(alpha), 1e-6), 0, 1)
    elif mat.kind == "gradient":
        alpha = (t - t.min()) / max(np.ptp(t), 1e-6)
    elif mat.kind == "bands":  # one or two broad bands, like a label on a bottle
        alpha = np.abs(y - 0.5) < 0.5 * w
    else:
        alpha = np.zeros_like(x)
    alpha = np.asarray(alpha, float)[..., None]
    img = c0 * (1 - alpha) + c1 * alpha
    return np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- families
# Each family returns (parts as (mesh, material) pairs, params). Sizes are metres; Z is up in
# the object's own frame, the object is roughly centred on its origin.

FamilyFn = Callable[[np.random.Generator], tuple[list[tuple[TriMesh, Material]], dict]]


def _size(rng: np.random.Generator) -> float:
    """Overall object scale, log-uniform 4 cm .. 30 cm."""
    return float(np.exp(rng.uniform(np.log(0.04), np.log(0.30))))


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def fam_box(rng):
    s = _size(rng)
    d = s * rng.uniform(0.15, 1.0, size=3)
    d[rng.integers(3)] = s
    return [(M.box(*d), random_material(rng))], {"dims": d.tolist()}


def fam_rounded_box(rng):
    s = _size(rng)
    d = s * rng.uniform(0.2, 1.0, size=3) / 2
    e1, e2 = rng.uniform(0.1, 0.6), rng.uniform(0.1, 0.6)
    return [(M.superellipsoid(*d, e1, e2), random_material(rng))], {"half": d.tolist(), "e": [e1, e2]}


def fam_superquadric(rng):
    s = _size(rng) / 2
    d = s * rng.uniform(0.3, 1.0, size=3)
    e1, e2 = rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0)
    return [(M.superellipsoid(*d, e1, e2), random_material(rng))], {"half": d.tolist(), "e": [e1, e2]}


def fam_cylinder(rng):
    s = _size(rng)
    r, h = s * rng.uniform(0.08, 0.5), s * rng.uniform(0.2, 1.0)
    return [(M.cylinder(r, h), random_material(rng))], {"r": r, "h": h}


def fam_cone(rng):
    s = _size(rng)
    rb = s * rng.uniform(0.15, 0.5)
    rt = rb * (0.0 if rng.random() < 0.5 else rng.uniform(0.1, 0.8))
    if rng.random() < 0.3:
        rb, rt = rt, rb
    h = s * rng.uniform(0.3, 1.0)
    return [(M.frustum(rb, rt, h), random_material(rng))], {"rb": rb, "rt": rt, "h": h}


def fam_ellipsoid(rng):
    s = _size(rng) / 2
    d = s * rng.uniform(0.35, 1.0, size=3)
    if rng.random() < 0.3:
        d[:] = d[0]
    return [(M.superellipsoid(*d, 1.0, 1.0), random_material(rng))], {"half": d.tolist()}


def fam_torus(rng):
    s = _size(rng) / 2
    minor = s * rng.uniform(0.08, 0.45)
    mesh = M.torus(s, minor)
    if rng.random() < 0.4:
        mesh = mesh.scaled([1.0, rng.uniform(0.5, 1.0), rng.uniform(0.6, 1.5)])
    return [(mesh, random_material(rng))], {"major": s, "minor": minor}


def fam_capsule(rng):
    s = _size(rng)
    r, length = s * rng.uniform(0.08, 0.3), s * rng.uniform(0.2, 0.9)
    return [(M.capsule(r, length), random_material(rng))], {"r": r, "l": length}


def fam_bottle(rng):
    """Lathe of a random smooth profile: bottles, vases, pins, bowls-like blobs."""
    s = _size(rng)
    k = int(rng.integers(4, 8))
    z = np.sort(rng.uniform(0, 1, k)) * s
    z[0], z[-1] = 0.0, s
    rad = s * rng.uniform(0.05, 0.35, k)
    zz = np.linspace(0, s, 24)
    rr = np.interp(zz, z, rad)
    rr = np.convolve(np.pad(rr, 2, mode="edge"), np.ones(5) / 5, mode="valid")
    r = np.concatenate([[0.0, rr[0]], rr, [rr[-1], 0.0]])
    zp = np.concatenate([[zz[0], zz[0]], zz, [zz[-1], zz[-1]]]) - s / 2
    return [(M.lathe(r, zp), random_material(rng, 0.4))], {"radii": rad.tolist()}


def _polygon(rng, r: float) -> tuple[np.ndarray, str]:
    kind = str(rng.choice(["ngon", "star", "blob"]))
    if kind == "ngon":
        n = int(rng.integers(3, 9))
        th = np.arange(n) * 2 * np.pi / n
        rad = np.full(n, r)
    elif kind == "star":
        n = int(rng.integers(4, 8)) * 2
        th = np.arange(n) * 2 * np.pi / n
        rad = np.where(np.arange(n) % 2 == 0, r, r * rng.uniform(0.35, 0.7))
    else:
        n = 40
        th = np.arange(n) * 2 * np.pi / n
        coef = rng.normal(0, 0.15, size=(4, 2))
        rad = r * (1 + sum(c[0] * np.cos((i + 2) * th) + c[1] * np.sin((i + 2) * th)
                           for i, c in enumerate(coef)))
        rad = np.clip(rad, 0.3 * r, 1.6 * r)
    pts = np.stack([rad * np.cos(th), rad * np.sin(th)], -1)
    pts[:, 1] *= rng.uniform(0.5, 1.0)
    return pts, kind


def fam_prism(rng):
    s = _size(rng)
    poly, kind = _polygon(rng, s / 2)
    h = s * rng.uniform(0.08, 0.8)
    mesh = M.prism(poly, h, smooth_sides=(kind == "blob"))
    return [(mesh, random_material(rng))], {"polygon": kind, "h": h}


def fam_letter(rng):
    """L, T or cross shapes from two or three bars."""
    s = _size(rng)
    w, t = s * rng.uniform(0.12, 0.35), s * rng.uniform(0.08, 0.35)
    a, b = s, s * rng.uniform(0.4, 1.0)
    kind = str(rng.choice(["L", "T", "X"]))
    mat = random_material(rng)
    bars = [M.box(a, w, t)]
    if kind == "L":
        bars.append(M.box(w, b, t).transformed(np.eye(3), [-a / 2 + w / 2, b / 2 - w / 2, 0]))
    elif kind == "T":
        bars.append(M.box(w, b, t).transformed(np.eye(3), [0, -b / 2 + w / 2, 0]))
        bars[0] = bars[0].transformed(np.eye(3), [0, w / 2, 0])
    else:
        bars.append(M.box(w, b, t))
    mats = [mat, mat if rng.random() < 0.7 else random_material(rng)]
    return list(zip(bars, mats)), {"letter": kind, "w": w, "t": t, "b": b}


def fam_tool(rng):
    """A handle with a head: hammers, screwdrivers, spatulas, mallets, brushes."""
    s = _size(rng) * 1.3
    hl, hr = s * rng.uniform(0.45, 0.8), s * rng.uniform(0.03, 0.08)
    handle = (M.capsule(hr, hl) if rng.random() < 0.5 else M.cylinder(hr, hl)).transformed(
        _rot("y", np.pi / 2), [-hl / 2, 0, 0])
    head_kind = str(rng.choice(["box", "cylinder", "cone", "sphere", "blade"]))
    hs = s * rng.uniform(0.12, 0.35)
    if head_kind == "box":
        head = M.box(hs * rng.uniform(0.3, 1), hs * rng.uniform(0.8, 2.5), hs * rng.uniform(0.3, 1))
        head = head.transformed(np.eye(3), [hs * 0.3, 0, 0])
    elif head_kind == "cylinder":
        hh = hs * rng.uniform(0.8, 2.0)
        head = M.cylinder(hs * rng.uniform(0.25, 0.5), hh).transformed(_rot("x", np.pi / 2), [hs * 0.3, 0, 0])
    elif head_kind == "cone":
        hh = hs * rng.uniform(1.0, 3.0)
        head = M.frustum(hr * rng.uniform(1.0, 2.0), hr * rng.uniform(0.0, 0.5), hh).transformed(
            _rot("y", np.pi / 2), [hh / 2, 0, 0])
    elif head_kind == "sphere":
        head = M.sphere(hs * rng.uniform(0.3, 0.6)).transformed(np.eye(3), [hs * 0.3, 0, 0])
    else:
        bl = hs * rng.uniform(1.5, 3.0)
        head = M.box(bl, hs * rng.uniform(0.5, 1.2), hr * 0.5).transformed(np.eye(3), [bl / 2, 0, 0])
    parts = [(handle, random_material(rng)), (head, random_material(rng, 0.7))]
    if rng.random() < 0.4:  # a ferrule / guard between handle and head
        guard = M.cylinder(hr * rng.uniform(1.3, 2.2), hr * rng.uniform(0.5, 2)).transformed(
            _rot("y", np.pi / 2), [0, 0, 0])
        parts.append((guard, random_material(rng, 0.9)))
    return parts, {"head": head_kind, "handle_len": hl, "head_size": hs}


def fam_mug(rng):
    s = _size(rng)
    r, h = s * rng.uniform(0.2, 0.45), s * rng.uniform(0.4, 1.0)
    body = M.cylinder(r, h) if rng.random() < 0.6 else M.frustum(r, r * rng.uniform(0.7, 1.3), h)
    hr = h * rng.uniform(0.2, 0.4)
    handle = M.torus(hr, hr * rng.uniform(0.15, 0.35)).transformed(_rot("x", np.pi / 2), [r, 0, 0])
    mat = random_material(rng, 0.6)
    return [(body, mat), (handle, mat if rng.random() < 0.7 else random_material(rng))], {"r": r, "h": h}


def fam_dumbbell(rng):
    s = _size(rng)
    bl, br = s, s * rng.uniform(0.04, 0.12)
    bar = M.cylinder(br, bl).transformed(_rot("y", np.pi / 2), [0, 0, 0])
    kind = str(rng.choice(["sphere", "box", "cylinder"]))
    es = s * rng.uniform(0.12, 0.3)
    ends = []
    for sign in (-1, 1):
        if kind == "sphere":
            e = M.sphere(es)
        elif kind == "box":
            e = M.box(es * 1.5, es * 1.5, es * 1.5)
        else:
            e = M.cylinder(es, es * rng.uniform(0.4, 1.0)).transformed(_rot("y", np.pi / 2), [0, 0, 0])
        ends.append(e.transformed(np.eye(3), [sign * bl / 2, 0, 0]))
    m_end = random_material(rng)
    return [(bar, random_material(rng)), (ends[0], m_end), (ends[1], m_end)], {"ends": kind}


def _random_primitive(rng, s: float) -> TriMesh:
    kind = rng.integers(6)
    d = s * rng.uniform(0.2, 0.6, size=3)
    if kind == 0:
        return M.box(*d)
    if kind == 1:
        return M.cylinder(d[0] / 2, d[1])
    if kind == 2:
        return M.sphere(d[0] / 2)
    if kind == 3:
        return M.frustum(d[0] / 2, 0.0, d[1])
    if kind == 4:
        return M.torus(d[0] / 2, d[0] / 2 * rng.uniform(0.15, 0.4))
    return M.capsule(d[0] / 4, d[1])


def fam_assembly(rng):
    """Two to four primitives stuck together at random offsets and orientations."""
    s = _size(rng)
    n = int(rng.integers(2, 5))
    parts = []
    for i in range(n):
        mesh = _random_primitive(rng, s)
        offset = np.zeros(3) if i == 0 else rng.normal(0, s * 0.22, 3)
        parts.append((mesh.transformed(_random_rotation(rng), offset), random_material(rng, 0.6)))
    return parts, {"parts": n}


def fam_blob(rng):
    """Organic closed shapes (stones, fruit, soap, toys): a sphere with a few smooth random
    bumps of low spatial frequency, stretched along its axes."""
    s = _size(rng) / 2
    modes = int(rng.integers(2, 7))
    w = rng.normal(size=(modes, 3))
    w *= (rng.uniform(1.0, 3.5, modes) / np.linalg.norm(w, axis=1))[:, None]
    amp, phase = rng.uniform(0.04, 0.25, modes), rng.uniform(0, 2 * np.pi, modes)

    def radius(d):
        return np.maximum(1.0 + np.cos(d @ w.T + phase) @ amp, 0.35)

    half = s * rng.uniform(0.3, 1.0, 3)
    half[rng.integers(3)] = s
    mesh = M.star_surface(radius).scaled(half / (1.0 + amp.sum()))
    return [(mesh, random_material(rng))], {"modes": modes, "half": half.tolist()}


def random_warp(rng, lo: np.ndarray, hi: np.ndarray):
    """A smooth warp of an object with bounds (lo, hi) along its longest axis: one or more of
    taper, twist and bend; returns (map (N, 3) -> (N, 3), params)."""
    centre, ext = (lo + hi) / 2, hi - lo
    order = np.argsort(ext)  # the longest axis last: the warp's axis
    basis, length = np.eye(3)[:, order], float(ext[order[-1]])
    kinds = [k for k in ("taper", "twist", "bend") if rng.random() < 0.5] or [str(rng.choice(["taper", "twist", "bend"]))]
    taper = rng.uniform(-1.2, 1.2) if "taper" in kinds else 0.0
    twist = rng.uniform(-np.pi, np.pi) if "twist" in kinds else 0.0
    # After taper and twist no point is further than `reach` from the axis; a bend radius
    # beyond it keeps the inner side from folding over (Jacobian determinant (R - x) / R > 0).
    reach = float(np.linalg.norm(ext[order[:2]] / 2)) * (1 + abs(taper) / 2)
    radius = max(length / rng.uniform(0.4, 1.6), 1.25 * reach) if "bend" in kinds else 0.0

    def fn(p):
        q = (p - centre) @ basis
        t = q[:, 2] / length  # -0.5 .. 0.5 along the axis
        q = q.copy()
        q[:, :2] *= (1.0 + taper * t)[:, None]
        c, s = np.cos(twist * t), np.sin(twist * t)
        q[:, 0], q[:, 1] = c * q[:, 0] - s * q[:, 1], s * q[:, 0] + c * q[:, 1]
        if radius:
            ang = q[:, 2] / radius
            r = radius - q[:, 0]
            q[:, 0], q[:, 2] = radius - r * np.cos(ang), r * np.sin(ang)
        return q @ basis.T + centre

    return fn, {"kinds": kinds, "taper": taper, "twist": twist, "bend_radius": radius}


FAMILIES: dict[str, FamilyFn] = {
    "box": fam_box,
    "rounded_box": fam_rounded_box,
    "superquadric": fam_superquadric,
    "cylinder": fam_cylinder,
    "cone": fam_cone,
    "ellipsoid": fam_ellipsoid,
    "torus": fam_torus,
    "capsule": fam_capsule,
    "bottle": fam_bottle,
    "prism": fam_prism,
    "letter": fam_letter,
    "tool": fam_tool,
    "mug": fam_mug,
    "dumbbell": fam_dumbbell,
    "assembly": fam_assembly,
    "blob": fam_blob,
}


def families(version: int = GENERATOR_VERSION) -> dict[str, FamilyFn]:
    """The shape families of a generator version."""
    if version not in GENERATOR_VERSIONS:
        raise ValueError(f"unknown generator version {version}; known: {GENERATOR_VERSIONS}")
    return {k: f for k, f in FAMILIES.items() if version >= 3 or k != "blob"}


def _bounds(raw) -> tuple[np.ndarray, np.ndarray]:
    return (np.min([m.bounds()[0] for m, _ in raw], axis=0),
            np.max([m.bounds()[1] for m, _ in raw], axis=0))


def make_class(index: int, seed: int, version: int = GENERATOR_VERSION) -> ClassSpec:
    """Class `index` of generator `version` seeded with `seed` (independent of how many are made)."""
    fams = families(version)
    rng = np.random.default_rng([version, seed, index])
    names = sorted(fams)
    family = names[int(rng.integers(len(names)))]
    raw, params = fams[family](rng)
    if version >= 3 and rng.random() < WARP_SHARE:
        lo, hi = _bounds(raw)
        fn, params["warp"] = random_warp(rng, lo, hi)
        # Fine enough that flat faces bend: about 12 edges along the warp axis.
        step = float(np.max(hi - lo)) / 12
        raw = [(M.warped(M.subdivided(m, step), fn), mat) for m, mat in raw]
    # Centre the object on its bounding-box middle.
    lo, hi = _bounds(raw)
    centre = (lo + hi) / 2
    parts = [Part(f"part{i}", m.transformed(np.eye(3), -centre), mat) for i, (m, mat) in enumerate(raw)]
    return ClassSpec(f"s{index:04d}_{family}", family, index, parts, params, version)


def write_class_model(spec: ClassSpec, folder: Path) -> Path:
    """Writes the class as folder/<name>.sdf with one OBJ/MTL(/PNG) per part; returns the SDF."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    visuals = []
    for part in spec.parts:
        tex = None
        if part.material.kind != "solid":
            tex = f"{part.name}.png"
            png = cv2.imencode(".png", texture_image(part.material)[:, :, ::-1])[1].tobytes()
            write_bytes(folder / tex, png)
        M.write_obj(folder / f"{part.name}.obj", part.mesh, part.name, part.material.colors[0], tex)
        visuals.append(
            f'      <visual name="{part.name}"><geometry><mesh><uri>{part.name}.obj</uri>'
            f"</mesh></geometry></visual>")
    sdf = "\n".join([
        '<?xml version="1.0"?>',
        '<sdf version="1.9">',
        f'  <model name="{spec.name}">',
        '    <link name="body">',
        *visuals,
        "    </link>",
        "  </model>",
        "</sdf>",
    ]) + "\n"
    path = folder / f"{spec.name}.sdf"
    write_text(path, sdf)
    meta = {"family": spec.family, "index": spec.index, "params": spec.params,
            "materials": [asdict(p.material) for p in spec.parts],
            "generator_version": spec.version}
    write_text(folder / "class.json", json.dumps(meta, indent=1, default=float))
    return path
