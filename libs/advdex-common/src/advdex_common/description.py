"""Kinematic descriptions: one small tree model of a hand (links, joints, primitive geoms) from which both the URDF
(for pytorch-kinematics) and the MuJoCo model are generated, so joint origins and limits live in one place.

Conventions (URDF's): a joint's ``xyz``/``rpy`` place the child link's frame in the parent link's frame, ``rpy``
being fixed-axis roll-pitch-yaw, R = Rz(yaw) @ Ry(pitch) @ Rx(roll); revolute joints turn about ``axis`` in the
child frame, prismatic joints slide along it. Geom sizes: box = full extents (x, y, z); capsule and cylinder =
(radius, length), the length of the axis segment (between the cap centres for a capsule), axis = the geom's local
z; sphere = (radius,). Masses in kg; inertia is derived from the collision geoms (solids of uniform density).

A hand's YAML (data/hands/*.yaml) describes its tree under ``kinematics:``; the limits of its actuated joints come
from the embodiment's ``joints:`` list and nowhere else. See docs/kinematics.md.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from advdex_common.errors import InputError

GEOM_SIZES = {"box": 3, "capsule": 2, "cylinder": 2, "sphere": 1}  # how many numbers each size has
GEOM_TYPES = tuple(GEOM_SIZES)
JOINT_TYPES = ("revolute", "prismatic", "fixed")
Vec3 = tuple[float, float, float]


def rpy_to_matrix(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw -> (3, 3) rotation Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    return Rotation.from_euler("xyz", rpy).as_matrix()


@dataclass(frozen=True)
class Geom:
    """A primitive shape on a link, placed by ``xyz``/``rpy`` in the link frame."""

    type: str
    size: tuple[float, ...]
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    collision: bool = True
    visual: bool = True

    @classmethod
    def segment(cls, type: str, radius: float, start, end, **kwargs) -> Geom:
        """A capsule or cylinder whose axis runs from ``start`` to ``end`` (link frame)."""
        start, end = np.asarray(start, float), np.asarray(end, float)
        direction = end - start
        length = float(np.linalg.norm(direction))
        if length == 0.0:
            raise InputError(f"{type} segment from {start.tolist()} to itself: give distinct end points")
        dx, dy, dz = direction / length
        rpy = (0.0, math.acos(max(-1.0, min(1.0, dz))), math.atan2(dy, dx))  # local z -> direction
        return cls(type, (radius, length), tuple(map(float, (start + end) / 2)), rpy, **kwargs)

    def volume(self) -> float:
        if self.type == "box":
            return math.prod(self.size)
        radius = self.size[0]
        sphere = 4 / 3 * math.pi * radius**3
        if self.type == "sphere":
            return sphere
        cylinder = math.pi * radius**2 * self.size[1]
        return cylinder + sphere if self.type == "capsule" else cylinder

    def central_inertia(self, mass: float) -> np.ndarray:
        """(3, 3) inertia about the geom's centre, in the geom's own axes, for a solid of this mass."""
        if self.type == "box":
            x2, y2, z2 = np.square(self.size)
            return mass / 12 * np.diag([y2 + z2, x2 + z2, x2 + y2])
        radius = self.size[0]
        if self.type == "sphere":
            return np.eye(3) * 0.4 * mass * radius**2
        length = self.size[1]
        if self.type == "cylinder":
            across = mass * (3 * radius**2 + length**2) / 12
            return np.diag([across, across, mass * radius**2 / 2])
        cylinder_volume = math.pi * radius**2 * length
        m_cyl = mass * cylinder_volume / self.volume()
        m_caps = mass - m_cyl
        along = m_cyl * radius**2 / 2 + m_caps * 0.4 * radius**2
        across = m_cyl * (length**2 / 12 + radius**2 / 4) + m_caps * (
            0.4 * radius**2 + length**2 / 4 + 3 * length * radius / 8
        )
        return np.diag([across, across, along])


@dataclass(frozen=True)
class Link:
    """A rigid body: its mass and the geoms that show it and collide."""

    name: str
    mass: float = 0.0
    geoms: tuple[Geom, ...] = ()

    def inertial(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass (3,) and inertia (3, 3) about it in link axes, the mass spread over the collision geoms
        by volume (over all geoms when none collides)."""
        solids = [g for g in self.geoms if g.collision] or list(self.geoms)
        if self.mass <= 0:
            raise InputError(f"link {self.name!r}: a massless link has no inertia")
        volumes = np.array([g.volume() for g in solids])
        masses = self.mass * volumes / volumes.sum()
        centres = np.array([g.xyz for g in solids])
        com = masses @ centres / self.mass
        inertia = np.zeros((3, 3))
        for geom, mass, centre in zip(solids, masses, centres, strict=True):
            rotation = rpy_to_matrix(geom.rpy)
            offset = centre - com
            inertia += rotation @ geom.central_inertia(mass) @ rotation.T
            inertia += mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
        inertia[np.abs(inertia) < 1e-12 * np.abs(inertia).max()] = 0.0  # rounding residue of the rotations
        return com, inertia


@dataclass(frozen=True)
class Coupling:
    """A passive joint that follows another: q = ratio * q_joint + offset (URDF ``mimic``)."""

    joint: str
    ratio: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Joint:
    """A joint from ``parent`` to ``child``; dynamics in SI units (revolute: limits rad, effort N m, velocity rad/s,
    damping N m s/rad, friction N m, armature kg m^2; prismatic: limits m, effort N, velocity m/s, damping
    N s/m, friction N, armature kg)."""

    name: str
    parent: str
    child: str
    type: str = "revolute"
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    coupling: Coupling | None = None
    effort: float = 1.0
    velocity: float = 3.0
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0


@dataclass(frozen=True)
class KinematicTree:
    """A tree of links joined by joints. ``root_xyz``/``root_rotation``: the root link's pose in the canonical
    wrist frame (MANO J0, model axes); ``exclude_contacts``: link pairs that may touch without colliding."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    root_xyz: Vec3 = (0.0, 0.0, 0.0)
    root_rotation: tuple[Vec3, Vec3, Vec3] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    exclude_contacts: tuple[tuple[str, str], ...] = field(default=())

    def __post_init__(self) -> None:
        _check_tree(self)

    @property
    def root(self) -> str:
        children = {j.child for j in self.joints}
        return next(link.name for link in self.links if link.name not in children)

    @property
    def actuated_joints(self) -> tuple[Joint, ...]:
        """Revolute and prismatic joints that are not coupled to another, in the order of ``joints``."""
        return tuple(j for j in self.joints if j.type != "fixed" and j.coupling is None)

    def joint(self, name: str) -> Joint:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"no joint {name!r} in kinematic tree {self.name!r}")

    def link(self, name: str) -> Link:
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"no link {name!r} in kinematic tree {self.name!r}")

    def to_urdf(self) -> str:
        """The tree as a URDF string (capsules written as cylinders of the same radius and overall length)."""
        robot = ET.Element("robot", name=self.name)
        for link in self.links:
            robot.append(_urdf_link(link))
        for joint in self.joints:
            robot.append(_urdf_joint(joint))
        ET.indent(robot)
        return ET.tostring(robot, encoding="unicode") + "\n"


def _check_tree(tree: KinematicTree) -> None:
    where = f"kinematic tree {tree.name!r}"
    link_names = [link.name for link in tree.links]
    joint_names = [j.name for j in tree.joints]
    for kind, names in (("link", link_names), ("joint", joint_names)):
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InputError(f"{where}: duplicate {kind} names {duplicates}")
    children = [j.child for j in tree.joints]
    roots = [n for n in link_names if n not in children]
    if len(roots) != 1 or len(set(children)) != len(children):
        raise InputError(f"{where}: expected one root link and one parent joint per other link, roots {roots}")
    for link in tree.links:
        _check_link(link, where)
    for joint in tree.joints:
        _check_joint(joint, set(link_names), set(joint_names), where)
    for pair in tree.exclude_contacts:
        if len(pair) != 2 or not set(pair) <= set(link_names):
            raise InputError(f"{where}: exclude_contacts entry {list(pair)} must name two links of the tree")
    rotation = np.asarray(tree.root_rotation, float)
    if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6):
        raise InputError(f"{where}: root rotation must be a 3x3 rotation matrix, got {rotation.tolist()}")
    if np.linalg.det(rotation) < 0:
        raise InputError(f"{where}: root rotation has determinant -1 (a reflection), expected a rotation")


def _check_link(link: Link, where: str) -> None:
    where = f"{where}, link {link.name!r}"
    if link.mass < 0 or (link.mass > 0 and not link.geoms):
        raise InputError(f"{where}: mass {link.mass} must be >= 0, and a link with mass needs a geom (its inertia)")
    for geom in link.geoms:
        if geom.type not in GEOM_TYPES:
            raise InputError(f"{where}: geom type must be one of {GEOM_TYPES}, got {geom.type!r}")
        if len(geom.size) != GEOM_SIZES[geom.type] or min(geom.size) <= 0:
            raise InputError(f"{where}: a {geom.type} needs {GEOM_SIZES[geom.type]} positive sizes, got {geom.size}")


def _check_joint(joint: Joint, links: set[str], joints: set[str], where: str) -> None:
    where = f"{where}, joint {joint.name!r}"
    if joint.type not in JOINT_TYPES:
        raise InputError(f"{where}: type must be one of {JOINT_TYPES}, got {joint.type!r}")
    if not {joint.parent, joint.child} <= links:
        raise InputError(f"{where}: parent {joint.parent!r} and child {joint.child!r} must be links of the tree")
    if joint.type == "fixed":
        return
    if not math.isclose(float(np.linalg.norm(joint.axis)), 1.0, abs_tol=1e-6):
        raise InputError(f"{where}: axis must be a unit vector, got {list(joint.axis)}")
    if not joint.lower <= joint.upper:
        raise InputError(f"{where}: lower limit {joint.lower} is above upper limit {joint.upper}")
    if joint.coupling is not None and joint.coupling.joint not in joints - {joint.name}:
        raise InputError(f"{where}: coupled to {joint.coupling.joint!r}, which is not another joint of the tree")


def _numbers(values) -> str:
    return " ".join(f"{float(v):.10g}" for v in values)


def _urdf_geometry(geom: Geom) -> ET.Element:
    geometry = ET.Element("geometry")
    if geom.type == "box":
        ET.SubElement(geometry, "box", size=_numbers(geom.size))
    elif geom.type == "sphere":
        ET.SubElement(geometry, "sphere", radius=_numbers(geom.size[:1]))
    else:
        radius, length = geom.size
        overall = length + 2 * radius if geom.type == "capsule" else length
        ET.SubElement(geometry, "cylinder", radius=_numbers([radius]), length=_numbers([overall]))
    return geometry


def _urdf_link(link: Link) -> ET.Element:
    element = ET.Element("link", name=link.name)
    if link.mass > 0:
        com, inertia = link.inertial()
        inertial = ET.SubElement(element, "inertial")
        ET.SubElement(inertial, "origin", xyz=_numbers(com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=_numbers([link.mass]))
        keys = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
        ET.SubElement(inertial, "inertia", {k: _numbers([inertia[ij]]) for k, ij in keys.items()})
    for role in ("visual", "collision"):
        for geom in link.geoms:
            if getattr(geom, role):
                shape = ET.SubElement(element, role)
                ET.SubElement(shape, "origin", xyz=_numbers(geom.xyz), rpy=_numbers(geom.rpy))
                shape.append(_urdf_geometry(geom))
    return element


def _urdf_joint(joint: Joint) -> ET.Element:
    element = ET.Element("joint", name=joint.name, type=joint.type)
    ET.SubElement(element, "origin", xyz=_numbers(joint.xyz), rpy=_numbers(joint.rpy))
    ET.SubElement(element, "parent", link=joint.parent)
    ET.SubElement(element, "child", link=joint.child)
    if joint.type == "fixed":
        return element
    ET.SubElement(element, "axis", xyz=_numbers(joint.axis))
    limits = {"lower": joint.lower, "upper": joint.upper, "effort": joint.effort, "velocity": joint.velocity}
    ET.SubElement(element, "limit", {k: _numbers([v]) for k, v in limits.items()})
    ET.SubElement(element, "dynamics", damping=_numbers([joint.damping]), friction=_numbers([joint.friction]))
    if joint.coupling is not None:
        coupling = joint.coupling
        mimic = {"joint": coupling.joint, "multiplier": _numbers([coupling.ratio])}
        ET.SubElement(element, "mimic", mimic, offset=_numbers([coupling.offset]))
    return element


# --- YAML -------------------------------------------------------------------------------------------------------

_PI_EXPRESSION = re.compile(r"^\s*(-?)\s*(?:(\d*\.?\d+)\s*\*\s*)?pi\s*(?:/\s*(\d*\.?\d+))?\s*$")


def _number(value, where: str) -> float:
    """A YAML number, or an angle written like ``pi``, ``-pi/2``, ``0.5*pi``."""
    if isinstance(value, bool):
        raise InputError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    match = _PI_EXPRESSION.match(value) if isinstance(value, str) else None
    if match is None:
        raise InputError(f"{where}: expected a number or an expression like '-pi/2', got {value!r}")
    sign, factor, divisor = match.groups()
    result = float(factor or 1.0) * math.pi / float(divisor or 1.0)
    return -result if sign else result


def _vector(value, length: int, where: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != length:
        raise InputError(f"{where}: expected a list of {length} numbers, got {value!r}")
    return tuple(_number(v, where) for v in value)


def _fields(entry, allowed: set[str], required: set[str], where: str) -> dict:
    if not isinstance(entry, dict):
        raise InputError(f"{where}: expected a mapping, got {entry!r}")
    unknown, missing = sorted(set(entry) - allowed), sorted(required - set(entry))
    if unknown or missing:
        raise InputError(f"{where}: unknown keys {unknown}, missing keys {missing} (allowed: {sorted(allowed)})")
    return entry


def _geom_from_yaml(entry, where: str) -> Geom:
    keys = {"type", "size", "radius", "xyz", "rpy", "fromto", "collision", "visual"}
    entry = _fields(entry, keys, {"type"}, where)
    kind = entry["type"]
    options = {k: bool(entry[k]) for k in ("collision", "visual") if k in entry}
    if kind in ("capsule", "cylinder"):
        _fields(entry, keys - {"size", "xyz", "rpy"}, {"radius", "fromto"}, f"{where} ({kind}: radius, fromto)")
        ends = _vector(entry["fromto"], 6, f"{where}.fromto")
        return Geom.segment(kind, _number(entry["radius"], f"{where}.radius"), ends[:3], ends[3:], **options)
    placement = {k: _vector(entry[k], 3, f"{where}.{k}") for k in ("xyz", "rpy") if k in entry}
    if kind == "box":
        _fields(entry, keys - {"radius", "fromto"}, {"size"}, f"{where} (box: size, xyz, rpy)")
        return Geom("box", _vector(entry["size"], 3, f"{where}.size"), **placement, **options)
    if kind == "sphere":
        _fields(entry, keys - {"size", "fromto", "rpy"}, {"radius"}, f"{where} (sphere: radius, xyz)")
        return Geom("sphere", (_number(entry["radius"], f"{where}.radius"),), **placement, **options)
    raise InputError(f"{where}: geom type must be one of {GEOM_TYPES}, got {kind!r}")


def _link_from_yaml(entry, where: str) -> Link:
    entry = _fields(entry, {"name", "mass", "geoms"}, {"name"}, where)
    where = f"{where} ({entry['name']})"
    geoms = tuple(_geom_from_yaml(g, f"{where}.geoms[{i}]") for i, g in enumerate(entry.get("geoms", [])))
    return Link(str(entry["name"]), _number(entry.get("mass", 0.0), f"{where}.mass"), geoms)


_DYNAMICS = ("effort", "velocity", "damping", "friction", "armature")


def _joint_from_yaml(entry, defaults: dict, limits: dict, where: str) -> Joint:
    keys = {"name", "type", "parent", "child", "xyz", "rpy", "axis", "lower", "upper", "coupled_to", "ratio"}
    entry = _fields(entry, keys | set(_DYNAMICS), {"name", "parent", "child"}, where)
    name = str(entry["name"])
    where = f"{where} ({name})"
    values = {k: _number(v, f"{where}.{k}") for k, v in {**defaults, **entry}.items() if k in _DYNAMICS}
    values.update({k: _vector(entry[k], 3, f"{where}.{k}") for k in ("xyz", "rpy", "axis") if k in entry})
    if "coupled_to" in entry:
        ratio = _number(entry.get("ratio", 1.0), f"{where}.ratio")
        values["coupling"] = Coupling(str(entry["coupled_to"]), ratio)
    elif "ratio" in entry:
        raise InputError(f"{where}: 'ratio' given without 'coupled_to'")
    own_limits = {k: _number(entry[k], f"{where}.{k}") for k in ("lower", "upper") if k in entry}
    if name in limits:
        if own_limits:
            raise InputError(f"{where}: an actuated joint takes its limits from the 'joints' list; remove them here")
        own_limits = limits[name]
    kind = entry.get("type", "revolute")
    if kind != "fixed" and set(own_limits) != {"lower", "upper"}:
        raise InputError(f"{where}: a {kind} joint needs 'lower' and 'upper' (or an entry in the 'joints' list)")
    return Joint(name, str(entry["parent"]), str(entry["child"]), kind, **values, **own_limits)


def from_yaml(path: str | Path) -> KinematicTree:
    """The kinematic tree of a hand YAML file (its ``kinematics:`` section, limits from ``joints:``)."""
    path = Path(path)
    try:
        spec = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise InputError(f"{path}: cannot read hand description ({err})") from None
    where = f"{path}: kinematics"
    if not isinstance(spec, dict) or not isinstance(spec.get("kinematics"), dict):
        raise InputError(f"{path}: no 'kinematics:' section (a mapping with 'links' and 'joints')")
    section = _fields(spec["kinematics"], {"joint_defaults", "links", "joints", "exclude_contacts"}, set(), where)
    defaults = _fields(section.get("joint_defaults", {}), set(_DYNAMICS), set(), f"{where}.joint_defaults")
    limits = {}
    for i, entry in enumerate(spec.get("joints") or []):
        if not isinstance(entry, dict) or not {"name", "lower", "upper"} <= set(entry):
            raise InputError(f"{path}: joints[{i}] needs 'name', 'lower' and 'upper', got {entry!r}")
        limits[entry["name"]] = {k: _number(entry[k], f"{path}: joints[{i}].{k}") for k in ("lower", "upper")}
    links = tuple(_link_from_yaml(e, f"{where}.links[{i}]") for i, e in enumerate(section.get("links", [])))
    joints = tuple(
        _joint_from_yaml(e, defaults, limits, f"{where}.joints[{i}]") for i, e in enumerate(section.get("joints", []))
    )
    frame = spec.get("wrist_frame", {})
    pose = {}
    if "xyz" in frame:
        pose["root_xyz"] = _vector(frame["xyz"], 3, f"{path}: wrist_frame.xyz")
    if "rotation" in frame:
        rows = frame["rotation"]
        if not isinstance(rows, list) or len(rows) != 3:
            raise InputError(f"{path}: wrist_frame.rotation must be 3 rows of 3 numbers, got {rows!r}")
        pose["root_rotation"] = tuple(_vector(r, 3, f"{path}: wrist_frame.rotation") for r in rows)
    excluded = tuple(tuple(pair) for pair in section.get("exclude_contacts", []))
    tree = KinematicTree(str(spec.get("name", path.stem)), links, joints, exclude_contacts=excluded, **pose)
    missing = sorted(set(limits) - {j.name for j in tree.actuated_joints})
    if missing:
        raise InputError(f"{path}: joints {missing} of the 'joints' list are not actuated joints of the kinematics")
    return tree


def load_hand_description(name: str) -> KinematicTree:
    """The kinematic tree of a packaged hand, e.g. ``load_hand_description("dexh13")``."""
    package_file = resources.files("advdex_common").joinpath(f"data/hands/{name}.yaml")
    if not package_file.is_file():
        raise InputError(f"no packaged hand description {name!r} (data/hands/{name}.yaml)")
    with resources.as_file(package_file) as path:
        return from_yaml(path)
