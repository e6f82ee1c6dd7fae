"""A URDF or SDFormat model description, edited where Drake's parser or simulator would balk:
its mesh references, URDF materials named but defined nowhere (a parse error), and link
inertias that are missing or unphysical (a simulation error, or a 1 kg m^2 SDFormat default
on a 5 cm object)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from graspdiagram.data.meshes import box_inertia, is_physical_inertia
from graspdiagram.data.prep_notes import Note
from graspdiagram.errors import ModelFileError

DEFAULT_MASS = 0.1  # kg, where a model gives none (pybullet's random_urdfs' own figure)
# What Drake's SDFormat parser reads in each element (drake/multibody/parsing/detail_sdf_*.cc);
# it warns about anything else (Gazebo's <plugin>, <sensor>, <material><script>, ...).
SDF_SUPPORTED = {
    "model": {"drake:joint", "drake:linear_bushing_rpy", "drake:linear_spring_damper", "drake:ball_constraint",
              "drake:tendon_constraint", "drake:collision_filter_group", "frame", "include", "joint", "link",
              "model", "pose", "static"},
    "link": {"drake:visual", "collision", "gravity", "inertial", "kinematic", "pose", "visual"},
    "visual": {"drake:perception_properties", "drake:illustration_properties", "geometry", "material", "pose",
               "drake:accepting_renderer"},
    "collision": {"drake:proximity_properties", "geometry", "laser_retro", "pose", "surface"},
    "material": {"ambient", "diffuse", "drake:diffuse_map", "emissive", "specular"},
}
SDF_EXPECTED = {("link", "gravity"): "true", ("link", "kinematic"): "false", ("collision", "laser_retro"): "0"}
FALLBACK_SIZE = np.full(3, 0.05)  # m, a link whose geometry has no size we can read


@dataclass
class MeshUse:
    """One <mesh> of a <visual> or <collision>."""

    uri_holder: ET.Element  # URDF <mesh> (filename attribute) or SDFormat <uri> (text)
    mesh: ET.Element
    owner: ET.Element  # the <visual> or <collision>
    link: ET.Element
    role: str  # "visual" or "collision"

    @property
    def uri(self) -> str:
        return (self.uri_holder.get("filename") if self.uri_holder.tag == "mesh" else self.uri_holder.text) or ""

    @uri.setter
    def uri(self, value: str) -> None:
        if self.uri_holder.tag == "mesh":
            self.uri_holder.set("filename", value)
        else:
            self.uri_holder.text = value


class Description:
    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            # Keep the file's own namespace prefixes: Drake reads its extensions by the literal
            # prefix ("drake:capsule"), and ElementTree would otherwise write them as "ns0:".
            self._prefixes: dict[str, str] = {}
            for _, (prefix, uri) in ET.iterparse(self.path, events=("start-ns",)):
                self._prefixes[uri] = prefix
                try:
                    ET.register_namespace(prefix, uri)
                except ValueError:  # a reserved prefix (ns0, ...): ElementTree's own names do
                    pass
            self.root = ET.parse(self.path).getroot()
        except ET.ParseError as err:
            raise ModelFileError(f"{self.path} is not well-formed XML ({err})", "repair or re-export the model file") from None
        self.urdf = self.root.tag == "robot"
        self.changed = False

    def meshes(self) -> list[MeshUse]:
        uses = []
        for link in self.root.iter("link"):
            for owner in list(link):
                if owner.tag not in ("visual", "collision"):
                    continue
                mesh = owner.find("geometry/mesh")
                holder = mesh if self.urdf else (mesh.find("uri") if mesh is not None else None)
                if mesh is not None and holder is not None:
                    uses.append(MeshUse(holder, mesh, owner, link, owner.tag))
        return uses

    def set_uri(self, use: MeshUse, uri: str) -> None:
        if use.uri != uri:
            use.uri = uri
            self.changed = True

    def remove(self, use: MeshUse) -> None:
        use.link.remove(use.owner)
        self.changed = True

    def visual_count(self) -> int:
        return sum(1 for link in self.root.iter("link") for v in link if v.tag == "visual")

    def drop_unread_elements(self) -> list[Note]:
        """Elements Drake's parser ignores with a warning each, gone from the copy: SDFormat's
        that it does not read, URDF <transmission>s (it warns about all but the simple kind,
        and an object has no actuators anyway)."""
        if self.urdf:
            transmissions = self.root.findall("transmission")
            for element in transmissions:
                self.root.remove(element)
            self.changed |= bool(transmissions)
            return [Note("ignored", "the URDF's <transmission> elements")] if transmissions else []
        dropped: list[str] = []

        def walk(element: ET.Element) -> None:
            kind = self._name(element.tag)
            allowed = SDF_SUPPORTED.get(kind)
            for child in list(element):
                name = self._name(child.tag)
                expected = SDF_EXPECTED.get((kind, name))
                unread = allowed is not None and name not in allowed and not name.startswith("drake:")
                if unread or (expected is not None and (child.text or "").strip().lower() not in (expected, "")):
                    element.remove(child)
                    dropped.append(f"<{name}>")
                else:
                    walk(child)

        walk(self.root)
        if not dropped:
            return []
        self.changed = True
        names = ", ".join(sorted(set(dropped)))
        return [Note("ignored", f"the SDFormat elements Drake does not read ({names})")]

    def textures(self) -> list[tuple[str, Callable[[str | None], None]]]:
        """(file name, set) of each texture the description gives a visual (URDF <texture
        filename>, SDFormat <drake:diffuse_map>); set(name) renames it, set(None) drops it."""
        found = []
        for parent in self.root.iter("material"):
            for child in list(parent):
                name = self._name(child.tag)
                if self.urdf and name == "texture" and child.get("filename"):
                    found.append((child.get("filename"), self._texture_setter(parent, child, "filename")))
                elif not self.urdf and name == "drake:diffuse_map" and (child.text or "").strip():
                    found.append((child.text.strip(), self._texture_setter(parent, child, None)))
        return found

    def _texture_setter(self, parent: ET.Element, element: ET.Element, attribute: str | None):
        def set_name(value: str | None) -> None:
            if value is None:
                parent.remove(element)
            elif attribute:
                element.set(attribute, value)
            else:
                element.text = value
            self.changed = True
        return set_name

    def _name(self, tag: str) -> str:
        """A tag as the file spells it ("drake:joint"), not as ElementTree does ("{uri}joint")."""
        if tag.startswith("{"):
            uri, local = tag[1:].split("}", 1)
            return f"{self._prefixes.get(uri, uri)}:{local}"
        return tag

    def drop_undefined_materials(self) -> list[Note]:
        """URDF visuals naming a material that no earlier <material> defines: Drake's parser
        stops there; without it the mesh's own material (or the default grey) shows."""
        if not self.urdf:
            return []
        defined = {m.get("name") for m in self.root.findall("material") if _has_colour(m)}
        notes = []
        for visual in self.root.iter("visual"):
            material = visual.find("material")
            if material is None:
                continue
            if _has_colour(material):
                defined.add(material.get("name"))
            elif material.get("name") not in defined:
                visual.remove(material)
                self.changed = True
                notes.append(Note("ignored", f"the material '{material.get('name')}' that the URDF defines nowhere"))
        return notes

    def fix_inertias(self, mesh_size: Callable[[MeshUse], np.ndarray | None]) -> list[Note]:
        """Each link with geometry whose inertia is missing or unphysical gets a solid box's of
        its geometry's size (its mass, or DEFAULT_MASS where it has none)."""
        uses = {id(u.owner): u for u in self.meshes()}
        notes = []
        for link in self.root.iter("link"):
            owners = [c for c in link if c.tag == "collision"] + [c for c in link if c.tag == "visual"]
            if not owners:
                continue
            if link.find("inertial") is not None and link.find("inertial").get("auto") == "true":
                continue  # SDFormat 1.11: the parser computes it
            mass, moments = self._inertia(link)
            if mass is not None and mass > 0 and moments is not None and is_physical_inertia(*moments):
                continue
            size = next((s for s in (self._size(o, uses, mesh_size) for o in owners) if s is not None), FALLBACK_SIZE)
            name = link.get("name", "")
            if mass is None or mass <= 0:
                mass = DEFAULT_MASS
                notes.append(Note("added", f"an inertia to link '{name}' (a {DEFAULT_MASS:g} kg solid box of its size)"))
            elif moments is None:
                notes.append(Note("added", f"an inertia to link '{name}' (a solid box of its size and mass)"))
            else:
                notes.append(Note("replaced", f"the unphysical inertia of link '{name}' by a solid box's of its size"))
            self._set_inertia(link, mass, box_inertia(mass, np.maximum(size, 1e-3)))
            self.changed = True
        return notes

    def text(self) -> str:
        return '<?xml version="1.0"?>\n' + ET.tostring(self.root, encoding="unicode") + "\n"

    def _inertia(self, link: ET.Element) -> tuple[float | None, list[float] | None]:
        """(mass, [ixx, iyy, izz]) as written; None for what is missing."""
        inertial = link.find("inertial")
        if inertial is None:
            return None, None
        mass_el, inertia = inertial.find("mass"), inertial.find("inertia")
        if mass_el is None:
            mass = None
        else:
            mass = _number(mass_el.get("value") if self.urdf else mass_el.text)
        if inertia is None:
            return mass, None
        read = inertia.get if self.urdf else (lambda k: _text(inertia, k))
        return mass, [_number(read(k)) or 0.0 for k in ("ixx", "iyy", "izz")]

    def _set_inertia(self, link: ET.Element, mass: float, moments: np.ndarray) -> None:
        inertial = link.find("inertial")
        if inertial is None:
            inertial = ET.Element("inertial")
            link.insert(0, inertial)
        values = dict(zip(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), [*moments, 0.0, 0.0, 0.0]))
        if self.urdf:
            _child(inertial, "mass").set("value", f"{mass:.6g}")
            inertia = _child(inertial, "inertia")
            for key, value in values.items():
                inertia.set(key, f"{value:.6g}")
        else:
            _child(inertial, "mass").text = f"{mass:.6g}"
            inertia = _child(inertial, "inertia")
            for key, value in values.items():
                _child(inertia, key).text = f"{value:.6g}"

    def _size(self, owner: ET.Element, uses: dict, mesh_size) -> np.ndarray | None:
        """The (3,) size of a visual's or collision's geometry, scaled."""
        geometry = owner.find("geometry")
        if geometry is None:
            return None
        if id(owner) in uses:
            use = uses[id(owner)]
            size = mesh_size(use)
            scale_text = use.mesh.get("scale") if self.urdf else _text(use.mesh, "scale")
            scale = np.array([float(v) for v in scale_text.split()]) if scale_text else np.ones(3)
            return None if size is None else size * scale
        for shape in geometry:
            kind = shape.tag.rsplit("}", 1)[-1].split(":")[-1]  # "drake:capsule" too
            value = (lambda k: shape.get(k)) if self.urdf else (lambda k: _text(shape, k))
            if kind == "box":
                return np.array([float(v) for v in (value("size") or "0 0 0").split()])
            if kind == "sphere":
                return np.full(3, 2 * (_number(value("radius")) or 0.0))
            if kind in ("cylinder", "capsule"):
                r, length = (_number(value(k)) or 0.0 for k in ("radius", "length"))
                return np.array([2 * r, 2 * r, length + (2 * r if kind == "capsule" else 0.0)])
        return None


def _has_colour(material: ET.Element) -> bool:
    return material.find("color") is not None or material.find("texture") is not None


def _number(text: str | None) -> float | None:
    try:
        return float(text) if text is not None else None
    except ValueError:
        return None


def _text(parent: ET.Element, tag: str) -> str | None:
    child = parent.find(tag)
    return child.text.strip() if child is not None and child.text else None


def _child(parent: ET.Element, tag: str) -> ET.Element:
    child = parent.find(tag)
    return child if child is not None else ET.SubElement(parent, tag)
