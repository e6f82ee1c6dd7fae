"""Writes the shipped household objects: models/objects/<name>/<name>.sdf and object.yaml.

Each object is one rigid body made of Drake primitives (visual and collision alike), with mass
and inertia computed from its parts at a per-object density, friction for grasping, and a
reference top-down grasp (object.yaml) that benchmarks compare against and scripted operators
use. The body frame O sits at the centre of the object's footprint on the table, +Z up.

Run after editing a spec:  .venv/bin/python models/objects/generate_objects.py
tests/test_objects.py checks that the committed files match what this script writes.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import CalcSpatialInertia, SpatialInertia

HERE = Path(__file__).resolve().parent
GENERATOR_VERSION = 1

# Lying along +X: cylinders and capsules in Drake are along their local Z.
ALONG_X = (0.0, math.pi / 2, 0.0)
ALONG_Y = (math.pi / 2, 0.0, 0.0)


@dataclass
class Part:
    name: str
    shape: str  # box | cylinder | capsule | sphere | ellipsoid
    size: tuple  # box (x, y, z); cylinder/capsule (radius, length); sphere (r,); ellipsoid (a, b, c)
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    rgba: tuple = (0.8, 0.8, 0.8, 1.0)


@dataclass
class ObjectSpec:
    name: str
    description: str
    mass: float  # kg, spread over the parts by volume
    parts: list[Part]
    grasp_xyz: tuple  # reference grasp point (pad centre) in O
    grasp_yaw: float = 0.0  # closing axis direction in the table plane (rad from +Y_O)
    grasp_width: float = 0.0  # expected width at the pads (m)
    look_alike: str = ""  # group name of objects made to confuse a matcher
    mu: float = 1.0
    tags: list[str] = field(default_factory=list)


def _shape(part: Part):
    s = part.size
    return {
        "box": lambda: Box(*s),
        "cylinder": lambda: Cylinder(s[0], s[1]),
        "capsule": lambda: Capsule(s[0], s[1]),
        "sphere": lambda: Sphere(s[0]),
        "ellipsoid": lambda: Ellipsoid(*s),
    }[part.shape]()


def _geometry_xml(part: Part) -> str:
    s = part.size
    if part.shape == "box":
        return f"<box><size>{s[0]:.5g} {s[1]:.5g} {s[2]:.5g}</size></box>"
    if part.shape in ("cylinder", "capsule"):
        tag = "cylinder" if part.shape == "cylinder" else "drake:capsule"
        return f"<{tag}><radius>{s[0]:.5g}</radius><length>{s[1]:.5g}</length></{tag}>"
    if part.shape == "sphere":
        return f"<sphere><radius>{s[0]:.5g}</radius></sphere>"
    return (
        f"<drake:ellipsoid><a>{s[0]:.5g}</a><b>{s[1]:.5g}</b><c>{s[2]:.5g}</c></drake:ellipsoid>"
    )


def _pose_xml(part: Part) -> str:
    x, y, z = part.xyz
    r, p, w = part.rpy
    return f"<pose>{x:.5g} {y:.5g} {z:.5g} {r:.6g} {p:.6g} {w:.6g}</pose>"


def _local_half_extents(part: Part) -> np.ndarray:
    s = part.size
    return np.array({
        "box": lambda: (s[0] / 2, s[1] / 2, s[2] / 2),
        "cylinder": lambda: (s[0], s[0], s[1] / 2),
        "capsule": lambda: (s[0], s[0], s[1] / 2 + s[0]),
        "sphere": lambda: (s[0], s[0], s[0]),
        "ellipsoid": lambda: tuple(s),
    }[part.shape]())


def bounding_box(spec: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box in O around all parts (each part's box, rotated: conservative)."""
    corners = []
    for part in spec.parts:
        h = _local_half_extents(part)
        R = RotationMatrix(RollPitchYaw(*part.rpy)).matrix()
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    corners.append(R @ (h * [sx, sy, sz]) + np.array(part.xyz))
    corners = np.array(corners)
    return corners.min(axis=0), corners.max(axis=0)


def _inertia(spec: ObjectSpec) -> SpatialInertia:
    """Uniform density over all parts (overlaps counted twice: fine for these small overlaps)."""
    volumes = [CalcSpatialInertia(_shape(p), 1.0).get_mass() for p in spec.parts]
    density = spec.mass / sum(volumes)
    total = SpatialInertia.Zero()
    for part in spec.parts:
        M_PPo = CalcSpatialInertia(_shape(part), density)
        X_OP = RigidTransform(RollPitchYaw(*part.rpy), np.array(part.xyz))
        total += M_PPo.ReExpress(X_OP.rotation()).Shift(-X_OP.translation())
    return total


def sdf_text(spec: ObjectSpec) -> str:
    M = _inertia(spec)
    com = M.get_com()
    I = M.CalcRotationalInertia().ShiftToCenterOfMass(M.get_mass(), com).CopyToFullMatrix3()
    parts_xml = []
    for part in spec.parts:
        hint = float(np.clip(0.8 * min(part.size), 0.004, 0.015))
        color = " ".join(f"{c:.3g}" for c in part.rgba)
        parts_xml.append(
            f"""    <visual name="{part.name}">
      {_pose_xml(part)}
      <geometry>{_geometry_xml(part)}</geometry>
      <material><diffuse>{color}</diffuse></material>
    </visual>
    <collision name="{part.name}">
      {_pose_xml(part)}
      <geometry>{_geometry_xml(part)}</geometry>
      <drake:proximity_properties>
        <drake:rigid_hydroelastic/>
        <drake:mesh_resolution_hint>{hint:.3g}</drake:mesh_resolution_hint>
        <drake:mu_dynamic>{spec.mu:.3g}</drake:mu_dynamic>
        <drake:mu_static>{spec.mu:.3g}</drake:mu_static>
        <drake:hunt_crossley_dissipation>3.0</drake:hunt_crossley_dissipation>
        <drake:relaxation_time>0.01</drake:relaxation_time>
      </drake:proximity_properties>
    </collision>"""
        )
    body = "\n".join(parts_xml)
    return f"""<?xml version="1.0"?>
<!-- Generated by models/objects/generate_objects.py (version {GENERATOR_VERSION}); edit the spec there. -->
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="{spec.name}">
  <link name="{spec.name}">
    <inertial>
      <pose>{com[0]:.5g} {com[1]:.5g} {com[2]:.5g} 0 0 0</pose>
      <mass>{spec.mass:.5g}</mass>
      <inertia>
        <ixx>{I[0, 0]:.4e}</ixx><iyy>{I[1, 1]:.4e}</iyy><izz>{I[2, 2]:.4e}</izz>
        <ixy>{I[0, 1]:.4e}</ixy><ixz>{I[0, 2]:.4e}</ixz><iyz>{I[1, 2]:.4e}</iyz>
      </inertia>
    </inertial>
{body}
  </link>
  </model>
</sdf>
"""


def yaml_text(spec: ObjectSpec) -> str:
    x, y, z = spec.grasp_xyz
    lo, hi = bounding_box(spec)
    radius = float(np.max(np.linalg.norm(np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]]), axis=1)))
    look = spec.look_alike or "none"
    tags = ", ".join(spec.tags)
    return f"""# Generated by models/objects/generate_objects.py (version {GENERATOR_VERSION}).
name: {spec.name}
description: {spec.description}
mass: {spec.mass:.4g}
look_alike: {look}
tags: [{tags}]
# Footprint: radius (m) of a circle about O holding the object's outline; height (m).
footprint_radius: {radius:.4g}
height: {hi[2]:.4g}
# Reference top-down grasp: pad centre in O (m), closing-axis yaw from +Y_O (rad), width (m).
reference_grasp:
  xyz: [{x:.4g}, {y:.4g}, {z:.4g}]
  yaw: {spec.grasp_yaw:.4g}
  width: {spec.grasp_width:.4g}
"""


GREY = (0.55, 0.56, 0.58, 1.0)
DARK = (0.12, 0.12, 0.13, 1.0)
WHITE = (0.92, 0.92, 0.90, 1.0)


def _lying_cylinder(name, r, length, x0, rgba, shape="cylinder") -> Part:
    """A cylinder lying on the table along +X, starting at x0."""
    return Part(name, shape, (r, length), (x0 + length / 2, 0, r), ALONG_X, rgba)


def _marker(name: str, cap_rgba: tuple) -> ObjectSpec:
    r = 0.0095
    return ObjectSpec(
        name,
        f"felt-tip marker with a {name.split('_')[1]} cap",
        0.018,
        [
            _lying_cylinder("barrel", r, 0.105, -0.07, WHITE),
            _lying_cylinder("cap", r + 0.0008, 0.035, 0.035, cap_rgba),
        ],
        grasp_xyz=(-0.02, 0, 0.012),
        grasp_width=2 * r,
        look_alike="marker",
        tags=["lying", "cylindrical"],
    )


def _screw(name: str, length: float, description: str) -> ObjectSpec:
    r, head_r, head_h = 0.0055, 0.0105, 0.007
    return ObjectSpec(
        name,
        description,
        0.012 + 0.25 * length,
        [
            _lying_cylinder("shank", r, length, -length / 2 + head_h / 2, GREY),
            Part("head", "cylinder", (head_r, head_h), (-length / 2, 0, head_r), ALONG_X, GREY),
        ],
        grasp_xyz=(0.005, 0, 0.012),
        grasp_width=2 * r,
        look_alike="screw",
        tags=["lying", "metal"],
    )


def specs() -> list[ObjectSpec]:
    red, blue, green = (0.8, 0.1, 0.1, 1), (0.1, 0.25, 0.8, 1), (0.1, 0.6, 0.2, 1)
    yellow, orange = (0.95, 0.8, 0.1, 1), (0.95, 0.45, 0.05, 1)
    brown = (0.55, 0.35, 0.18, 1)
    return [
        ObjectSpec(
            "screwdriver",
            "flat screwdriver with a red handle",
            0.06,
            [
                _lying_cylinder("handle", 0.014, 0.1, -0.09, red),
                Part("shaft", "cylinder", (0.0035, 0.085), (0.0525, 0, 0.014), ALONG_X, GREY),
                Part("tip", "box", (0.006, 0.009, 0.0015), (0.096, 0, 0.014), (0, 0, 0), GREY),
            ],
            grasp_xyz=(-0.045, 0, 0.014),
            grasp_width=0.028,
            tags=["lying", "tool"],
        ),
        ObjectSpec(
            "spoon",
            "chunky plastic spoon",
            0.03,
            [
                Part("handle", "box", (0.12, 0.016, 0.014), (-0.04, 0, 0.007), (0, 0, 0), green),
                Part("bowl", "ellipsoid", (0.032, 0.022, 0.011), (0.05, 0, 0.011), (0, 0, 0), green),
            ],
            grasp_xyz=(-0.04, 0, 0.012),
            grasp_width=0.016,
            tags=["lying", "cutlery"],
        ),
        ObjectSpec(
            "mug",
            "blue coffee mug with a handle",
            0.25,
            [
                Part("body", "cylinder", (0.032, 0.085), (0, 0, 0.0425), (0, 0, 0), blue),
                Part("handle", "box", (0.03, 0.012, 0.055), (0.045, 0, 0.045), (0, 0, 0), blue),
            ],
            grasp_xyz=(0, 0, 0.06),
            grasp_width=0.064,
            tags=["standing", "kitchen"],
        ),
        ObjectSpec(
            "toy_car",
            "small red toy car",
            0.08,
            [
                Part("chassis", "box", (0.09, 0.042, 0.022), (0, 0, 0.019), (0, 0, 0), red),
                Part("cabin", "box", (0.045, 0.036, 0.02), (-0.005, 0, 0.04), (0, 0, 0), (0.7, 0.85, 0.95, 1)),
            ]
            + [
                Part(f"wheel{i}", "cylinder", (0.011, 0.008), (sx * 0.03, sy * 0.022, 0.011), ALONG_Y, DARK)
                for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
            ],
            grasp_xyz=(0, 0, 0.03),
            grasp_width=0.042,
            tags=["toy"],
        ),
        _screw("screw_long", 0.07, "long hex-head bolt"),
        _screw("screw_short", 0.045, "short hex-head bolt"),
        _marker("marker_red", red),
        _marker("marker_blue", blue),
        _ring("tape_roll", "roll of masking tape", 8, 0.032, 0.016, 0.045,
              ((0.7, 0.67, 0.63, 1), (0.75, 0.72, 0.68, 1)), 0.09, grasp_z=0.03),
        ObjectSpec(
            "small_box",
            "small cardboard box",
            0.06,
            [Part("box", "box", (0.06, 0.045, 0.05), (0, 0, 0.025), (0, 0, 0), brown)],
            grasp_xyz=(0, 0, 0.03),
            grasp_width=0.045,
            tags=["box"],
        ),
        ObjectSpec(
            "bottle",
            "small green plastic bottle",
            0.12,
            [
                Part("body", "cylinder", (0.026, 0.11), (0, 0, 0.055), (0, 0, 0), (0.2, 0.55, 0.3, 1)),
                Part("neck", "cylinder", (0.012, 0.025), (0, 0, 0.1225), (0, 0, 0), (0.2, 0.55, 0.3, 1)),
                Part("cap", "cylinder", (0.013, 0.012), (0, 0, 0.141), (0, 0, 0), WHITE),
            ],
            grasp_xyz=(0, 0, 0.075),
            grasp_width=0.052,
            tags=["standing", "kitchen"],
        ),
        ObjectSpec(
            "banana",
            "banana-like curved fruit",
            0.12,
            [
                Part(
                    f"seg{i}",
                    "capsule",
                    (0.016, 0.05),
                    (0.055 * math.sin(a), 0.07 * (1 - math.cos(a)) - 0.02, 0.016),
                    (0, math.pi / 2, a),
                    yellow,
                )
                for i, a in enumerate(np.linspace(-0.6, 0.6, 3))
            ],
            grasp_xyz=(0, -0.02, 0.016),
            grasp_width=0.032,
            tags=["lying", "fruit"],
        ),
        ObjectSpec(
            "clothes_peg",
            "wooden clothes peg",
            0.01,
            [
                Part("jaw_a", "box", (0.072, 0.008, 0.012), (0, 0.005, 0.006), (0, 0, 0), (0.8, 0.65, 0.45, 1)),
                Part("jaw_b", "box", (0.072, 0.008, 0.012), (0, -0.005, 0.006), (0, 0, 0), (0.8, 0.65, 0.45, 1)),
                Part("spring", "cylinder", (0.004, 0.02), (0.005, 0, 0.006), ALONG_Y, GREY),
            ],
            grasp_xyz=(-0.015, 0, 0.008),
            grasp_width=0.018,
            tags=["lying"],
        ),
        ObjectSpec(
            "duck_toy",
            "yellow rubber duck",
            0.05,
            [
                Part("body", "ellipsoid", (0.04, 0.028, 0.022), (0, 0, 0.022), (0, 0, 0), yellow),
                Part("head", "sphere", (0.016,), (0.025, 0, 0.05), (0, 0, 0), yellow),
                Part("beak", "box", (0.016, 0.012, 0.006), (0.045, 0, 0.05), (0, 0, 0), orange),
            ],
            grasp_xyz=(-0.005, 0, 0.025),
            grasp_width=0.056,
            tags=["toy"],
        ),
        ObjectSpec(
            "cup",
            "white paper cup",
            0.03,
            [Part("body", "cylinder", (0.03, 0.09), (0, 0, 0.045), (0, 0, 0), WHITE)],
            grasp_xyz=(0, 0, 0.06),
            grasp_width=0.06,
            tags=["standing", "kitchen"],
        ),
        ObjectSpec(
            "brush",
            "scrubbing brush with a wooden handle",
            0.07,
            [
                Part("handle", "box", (0.12, 0.02, 0.016), (-0.05, 0, 0.008), (0, 0, 0), brown),
                Part("head", "box", (0.05, 0.036, 0.02), (0.035, 0, 0.016), (0, 0, 0), brown),
                Part("bristles", "box", (0.046, 0.032, 0.006), (0.035, 0, 0.003), (0, 0, 0), DARK),
            ],
            grasp_xyz=(-0.06, 0, 0.012),
            grasp_width=0.02,
            tags=["lying", "tool"],
        ),
        ObjectSpec(
            "battery",
            "C-size battery",
            0.065,
            [
                _lying_cylinder("can", 0.0125, 0.048, -0.024, (0.15, 0.15, 0.15, 1)),
                _lying_cylinder("band", 0.0127, 0.016, 0.006, (0.85, 0.6, 0.1, 1)),
                Part("tip", "cylinder", (0.004, 0.003), (0.0255, 0, 0.0125), ALONG_X, GREY),
            ],
            grasp_xyz=(0, 0, 0.0125),
            grasp_width=0.025,
            tags=["lying", "cylindrical"],
        ),
        ObjectSpec(
            "wood_block",
            "wooden toy block",
            0.04,
            [Part("block", "box", (0.04, 0.04, 0.04), (0, 0, 0.02), (0, 0, 0), (0.85, 0.6, 0.3, 1))],
            grasp_xyz=(0, 0, 0.025),
            grasp_width=0.04,
            tags=["box", "toy"],
        ),
    ]


def _ring(name: str, description: str, n_seg: int, r_mid: float, wall: float, height: float,
          colours: tuple, mass: float, grasp_z: float) -> ObjectSpec:
    """A ring of box segments round a hole (segment i in colours[i % len]), standing on the
    table, grasped across its wall."""
    parts = []
    for i in range(n_seg):
        a = 2 * math.pi * i / n_seg
        seg_len = 2 * (r_mid + wall / 2) * math.tan(math.pi / n_seg) + 0.001
        parts.append(Part(f"ring{i}", "box", (wall, seg_len, height),
                          (r_mid * math.cos(a), r_mid * math.sin(a), height / 2), (0, 0, a),
                          colours[i % len(colours)]))
    return ObjectSpec(name, description, mass, parts, grasp_xyz=(0, r_mid, grasp_z), grasp_yaw=0.0,
                      grasp_width=wall, tags=["standing", "ring"])


def trait_specs() -> list[ObjectSpec]:
    """Development probes of the traits the single-demo evaluation objects that fail share (a
    ring, a tall object standing, a thin one lying): other sizes and colours, in no set of the
    household objects (models/trait_objects; docs/evaluation.md)."""
    return [
        _ring("ring_probe", "rubber ring", 10, 0.040, 0.012, 0.030, ((0.2, 0.45, 0.75, 1),), 0.06, grasp_z=0.021),
        ObjectSpec(
            "tall_probe",
            "tall tin can",
            0.15,
            [Part("body", "cylinder", (0.024, 0.13), (0, 0, 0.065), (0, 0, 0), (0.7, 0.3, 0.25, 1)),
             Part("lid", "cylinder", (0.0245, 0.006), (0, 0, 0.133), (0, 0, 0), GREY)],
            grasp_xyz=(0, 0, 0.09),
            grasp_width=0.048,
            tags=["standing", "tall"],
        ),
        ObjectSpec(
            "stick_probe",
            "thin wooden dowel",
            0.012,
            [_lying_cylinder("dowel", 0.008, 0.14, -0.07, (0.75, 0.55, 0.3, 1))],
            grasp_xyz=(0.01, 0, 0.01),
            grasp_width=0.016,
            tags=["lying", "cylindrical"],
        ),
    ]


def write_all(out: Path, which=None) -> list[Path]:
    written = []
    for spec in (which or specs)():
        folder = out / spec.name
        folder.mkdir(parents=True, exist_ok=True)
        for fname, text in ((f"{spec.name}.sdf", sdf_text(spec)), ("object.yaml", yaml_text(spec))):
            (folder / fname).write_text(text)
            written.append(folder / fname)
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--traits", action="store_true",
                        help="the development trait probes (models/trait_objects) instead of the household objects")
    args = parser.parse_args()
    out = args.out or (HERE.parent / "trait_objects" if args.traits else HERE)
    files = write_all(out, trait_specs if args.traits else specs)
    print(f"wrote {len(files)} files under {out}")


if __name__ == "__main__":
    main()
