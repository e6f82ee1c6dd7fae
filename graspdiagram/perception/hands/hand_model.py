"""The simulated person's right hand: dimensions, and the SDF written from them.

Hand frame H: origin at the wrist key point, +X toward the thumb side (radial), +Y toward the
fingers (distal), +Z out of the palm (palmar). Palm + forearm stub are one body; each finger
has three phalanges on revolute flexion joints (abduction is a fixed spread); the thumb has a
two-joint CMC (palmar abduction, opposition) and MCP / IP flexion. Every link starts at its
joint, its +Y runs along the bone, and flexion about +X curls it toward the palm.

Frames named after the 21 MediaPipe key points (`KEYPOINT_FRAMES`) sit at the joints and the
finger tips, so a simulated tracker reports exactly what MediaPipe would, from the plant.

Regenerate the shipped model after editing the numbers:
    .venv/bin/python -m graspdiagram.perception.hands.hand_model
(tests/test_sim_hand.py checks that models/hand/hand.sdf matches this file.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from graspdiagram.atomic import write_text

SKIN_RGBA = (0.89, 0.69, 0.57, 1.0)
MODEL_NAME = "hand"
PALM = "palm"


@dataclass(frozen=True)
class FingerSpec:
    name: str
    base_xyz: tuple[float, float, float]  # the MCP (or thumb CMC) in H
    spread: float  # fixed rotation about +Z_H (rad); positive turns the finger ulnar-ward
    lengths: tuple[float, float, float]  # bone lengths; the last one ends at the finger tip
    radius: float  # proximal phalanx radius; distal ones are thinner


# An adult right hand (hand length ~0.19 m, palm breadth ~0.08 m).
FINGERS = (
    FingerSpec("index", (0.028, 0.090, 0.0), -0.10, (0.042, 0.025, 0.021), 0.0085),
    FingerSpec("middle", (0.007, 0.094, 0.0), 0.0, (0.046, 0.029, 0.022), 0.0090),
    FingerSpec("ring", (-0.013, 0.089, 0.0), 0.08, (0.043, 0.027, 0.022), 0.0085),
    FingerSpec("pinky", (-0.031, 0.080, 0.0), 0.16, (0.034, 0.020, 0.019), 0.0075),
)
THUMB = FingerSpec("thumb", (0.022, 0.022, 0.006), -0.80, (0.043, 0.031, 0.027), 0.0110)

FINGER_LINKS = ("proximal", "middle", "distal")
THUMB_LINKS = ("metacarpal", "proximal", "distal")
FINGER_JOINTS = ("mcp", "pip", "dip")
THUMB_JOINTS = ("cmc_opp", "mcp", "ip")  # plus thumb_cmc_abd before cmc_opp

# Joint limits (rad).
LIMITS = {
    "mcp": (-0.35, 1.6),
    "pip": (0.0, 1.9),
    "dip": (0.0, 1.4),
    "thumb_cmc_abd": (-0.3, 1.4),
    "thumb_cmc_opp": (-0.6, 1.3),
    "thumb_mcp": (-0.3, 1.2),
    "thumb_ip": (-0.3, 1.4),
}

# The 21 key points in MediaPipe order: (frame name, link it is attached to, offset along +Y).
KEYPOINT_FRAMES: list[tuple[str, str, float]] = [("wrist", PALM, 0.0)]
KEYPOINT_FRAMES += [
    ("thumb_cmc", "thumb_metacarpal", 0.0),
    ("thumb_mcp", "thumb_proximal", 0.0),
    ("thumb_ip", "thumb_distal", 0.0),
    ("thumb_tip", "thumb_distal", THUMB.lengths[2]),
]
for _f in FINGERS:
    KEYPOINT_FRAMES += [
        (f"{_f.name}_mcp", f"{_f.name}_proximal", 0.0),
        (f"{_f.name}_pip", f"{_f.name}_middle", 0.0),
        (f"{_f.name}_dip", f"{_f.name}_distal", 0.0),
        (f"{_f.name}_tip", f"{_f.name}_distal", _f.lengths[2]),
    ]
KEYPOINT_NAMES = [name for name, _, _ in KEYPOINT_FRAMES]
TIP_RADIUS = {f.name: f.radius * 0.81 for f in (*FINGERS, THUMB)}  # distal radius (see below)


def joint_names() -> list[str]:
    """The revolute joints' names in the SDF (each key point's name + "_joint")."""
    names = ["thumb_cmc_abd"] + [f"thumb_{j}" for j in THUMB_JOINTS]
    for f in FINGERS:
        names += [f"{f.name}_{j}" for j in FINGER_JOINTS]
    return [n + "_joint" for n in names]


def _fmt(values) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _inertial(mass: float, radius: float, length: float, centre_y: float) -> str:
    # a solid cylinder along +Y: good enough for a hand that is posed, not simulated in force
    ixx = mass * (3 * radius**2 + length**2) / 12.0
    iyy = mass * radius**2 / 2.0
    return (
        f"      <inertial><pose>0 {centre_y:.6g} 0 0 0 0</pose><mass>{mass:.6g}</mass>\n"
        f"        <inertia><ixx>{ixx:.4e}</ixx><iyy>{iyy:.4e}</iyy><izz>{ixx:.4e}</izz>"
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>\n"
    )


def _visual(name: str, shape_xml: str, xyz, rpy=(0.0, 0.0, 0.0)) -> str:
    return (
        f'      <visual name="{name}"><pose>{_fmt((*xyz, *rpy))}</pose>\n'
        f"        <geometry>{shape_xml}</geometry>\n"
        f"        <material><diffuse>{_fmt(SKIN_RGBA)}</diffuse></material></visual>\n"
    )


def _bone_visual(name: str, radius: float, length: float, is_tip: bool) -> str:
    """A capsule from the joint along +Y; a tip bone's end cap ends exactly at the tip."""
    core = max(length - radius, 1e-4) if is_tip else length
    capsule = f"<capsule><radius>{radius:.6g}</radius><length>{core:.6g}</length></capsule>"
    # Drake capsules run along their local Z; roll -90 degrees puts Z along +Y.
    return _visual(name, capsule, (0.0, core / 2.0, 0.0), (-math.pi / 2, 0.0, 0.0))


def _link(name: str, pose_parent: str, xyz, rpy, body_xml: str) -> str:
    return (
        f'    <link name="{name}">\n'
        f'      <pose relative_to="{pose_parent}">{_fmt((*xyz, *rpy))}</pose>\n'
        f"{body_xml}    </link>\n"
    )


def _joint(name: str, parent: str, child: str, axis=(1.0, 0.0, 0.0)) -> str:
    key = name if name in LIMITS else name.split("_")[-1]
    lo, hi = LIMITS[key]
    return (
        f'    <joint name="{name}_joint" type="revolute">\n'
        f"      <parent>{parent}</parent><child>{child}</child>\n"
        f"      <axis><xyz>{_fmt(axis)}</xyz>\n"
        f"        <limit><lower>{lo}</lower><upper>{hi}</upper><effort>5</effort></limit>\n"
        f"        <dynamics><damping>0.05</damping></dynamics></axis>\n"
        f"    </joint>\n"
    )


def _chain(spec: FingerSpec, link_names, joint_names_, first_parent: str, first_pose_parent: str,
           first_xyz, first_rpy, first_axis=(1.0, 0.0, 0.0)) -> str:
    xml = ""
    parent, pose_parent, xyz, rpy = first_parent, first_pose_parent, first_xyz, first_rpy
    radius = spec.radius
    for i, (link, joint) in enumerate(zip(link_names, joint_names_)):
        full = f"{spec.name}_{link}"
        length = spec.lengths[i]
        is_tip = i == len(link_names) - 1
        body = _inertial(0.012 if i == 0 else 0.008, radius, length, length / 2.0)
        body += _bone_visual(f"{full}_visual", radius, length, is_tip)
        xml += _link(full, pose_parent, xyz, rpy, body)
        xml += _joint(f"{spec.name}_{joint}", parent, full, first_axis if i == 0 else (1.0, 0.0, 0.0))
        parent, pose_parent, xyz, rpy = full, full, (0.0, length, 0.0), (0.0, 0.0, 0.0)
        radius *= 0.9
    return xml


def hand_sdf() -> str:
    """The SDF text of the hand model (deterministic)."""
    palm_body = (
        "      <inertial><pose>0 0.04 0 0 0 0</pose><mass>0.45</mass>\n"
        "        <inertia><ixx>3.2e-04</ixx><iyy>2.2e-04</iyy><izz>5.0e-04</izz>"
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>\n"
    )
    palm_body += _visual(
        "palm_visual",
        "<ellipsoid><radii>0.041 0.052 0.0135</radii></ellipsoid>",
        (-0.001, 0.047, 0.0),
    )
    palm_body += _visual(
        "knuckles_visual",
        "<capsule><radius>0.0125</radius><length>0.052</length></capsule>",
        (-0.002, 0.083, -0.001),
        (0.0, math.pi / 2 + 0.10, 0.0),
    )
    palm_body += _visual(
        "thenar_visual",
        "<ellipsoid><radii>0.017 0.027 0.0125</radii></ellipsoid>",
        (0.021, 0.033, 0.006),
        (0.0, 0.0, -0.5),
    )
    palm_body += _visual(
        "forearm_visual",
        "<capsule><radius>0.026</radius><length>0.14</length></capsule>",
        (0.0, -0.085, 0.0),
        (-math.pi / 2, 0.0, 0.0),
    )
    xml = ['<?xml version="1.0"?>\n',
           "<!-- Generated by graspdiagram/perception/hands/hand_model.py; edit the numbers there. -->\n",
           '<sdf version="1.9">\n', f'  <model name="{MODEL_NAME}">\n']
    xml.append(_link(PALM, "__model__", (0, 0, 0), (0, 0, 0), palm_body))
    # Thumb: a small CMC link carries the palmar-abduction joint, then the opposition joint.
    cmc_body = _inertial(0.004, 0.008, 0.01, 0.0)
    xml.append(_link("thumb_cmc_link", PALM, THUMB.base_xyz, (0.0, 0.0, THUMB.spread), cmc_body))
    xml.append(_joint("thumb_cmc_abd", PALM, "thumb_cmc_link"))
    # the opposition joint swings the thumb across the palm: about the link's +Z, not +X
    thumb_chain = _chain(THUMB, THUMB_LINKS, THUMB_JOINTS, "thumb_cmc_link", "thumb_cmc_link",
                         (0, 0, 0), (0, 0, 0), first_axis=(0.0, 0.0, 1.0))
    xml.append(thumb_chain)
    for f in FINGERS:
        xml.append(_chain(f, FINGER_LINKS, FINGER_JOINTS, PALM, PALM, f.base_xyz, (0.0, 0.0, f.spread)))
    for name, link, offset in KEYPOINT_FRAMES:
        xml.append(
            f'    <frame name="{name}" attached_to="{link}">'
            f'<pose relative_to="{link}">0 {offset:.6g} 0 0 0 0</pose></frame>\n'
        )
    xml.append("  </model>\n</sdf>\n")
    return "".join(xml)


def write_hand_sdf(path: Path) -> None:
    write_text(path, hand_sdf())


if __name__ == "__main__":
    from graspdiagram.paths import models_dir

    target = models_dir() / "hand" / "hand.sdf"
    write_hand_sdf(target)
    print(f"wrote {target}")
