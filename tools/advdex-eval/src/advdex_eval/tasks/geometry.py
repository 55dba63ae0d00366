"""Object geometry the tasks share: things made of convex parts (trimesh parts <-> MuJoCo geoms), hollow
receptacles from box walls, and how a thing becomes a body of the scene (contacts, masses; docs/tasks.md)."""

from __future__ import annotations

import functools
import zlib
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

N_POINTS = 1024  # surface points per object
# Contact bits: dynamic geoms (objects, hand) collide with everything; static ones (table, floor, fixtures on
# mocap bodies) only with dynamic ones, so that a fixture resting on the table costs no contacts.
DYNAMIC, STATIC = (1, 1), (2, 1)  # (contype, conaffinity)
FRICTION = (0.8, 0.005, 0.0001)
# Stiff contacts on the objects' side: MuJoCo's default (0.02 s) lets a light object squeezed by 40 N sink
# 1.5 cm into the gripper's pads; 0.004 s (2 physics steps, the shortest it allows) keeps it to 2 mm. The
# large solmix makes these win over the other geom's (hands keep their own friction and condim).
SOLREF, SOLMIX = (0.004, 1.0), 100.0
GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (w-first) of a rotation by ``yaw`` about +z."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def euler_quat(rx: float = 0.0, ry: float = 0.0, rz: float = 0.0) -> tuple[float, float, float, float]:
    """Quaternion (w-first) of extrinsic x, y, z rotations."""
    return tuple(float(v) for v in Rotation.from_euler("xyz", [rx, ry, rz]).as_quat(scalar_first=True))


@dataclass(frozen=True, eq=False)
class Part:
    """One convex piece of an object, in the object's frame. ``size`` is MuJoCo's: half extents (box), radius
    (sphere), radii (ellipsoid), radius + half length (cylinder, capsule: along the part's z). A "mesh" part
    carries its trimesh; MuJoCo collides with its convex hull."""

    shape: str
    size: tuple[float, ...] = ()
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] | None = None
    mesh: trimesh.Trimesh | None = None
    visual: bool = False  # appearance only: no contact, no mass

    def trimesh(self) -> trimesh.Trimesh:
        s = self.size
        if self.shape == "box":
            mesh = trimesh.creation.box(extents=np.multiply(s, 2))
        elif self.shape in ("sphere", "ellipsoid"):
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
            mesh.vertices *= np.broadcast_to(s, 3)
        elif self.shape == "cylinder":
            mesh = trimesh.creation.cylinder(radius=s[0], height=2 * s[1], sections=24)
        elif self.shape == "capsule":
            mesh = trimesh.creation.capsule(height=2 * s[1], radius=s[0], count=(12, 12))
        else:
            mesh = self.mesh.copy()
        transform = np.eye(4)
        transform[:3, :3] = Rotation.from_quat(self.quat, scalar_first=True).as_matrix()
        transform[:3, 3] = self.pos
        return mesh.apply_transform(transform)


@dataclass(frozen=True, eq=False)
class Thing:
    """An object or fixture made of parts: ``key`` names it in the catalogue, ``label`` in instructions. A
    fixture (mass 0) sits on a mocap body: static, placed by reset."""

    key: str
    label: str
    parts: tuple[Part, ...]
    mass: float = 0.0
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    condim: int = 3
    priority: int = 0  # a contact takes the condim and friction of its higher-priority geom (else the larger)

    @functools.cached_property
    def mesh(self) -> trimesh.Trimesh:
        """The surface of the solid parts (of all parts for a marker that has none), in the object's frame."""
        solid = [p for p in self.parts if not p.visual] or self.parts
        return trimesh.util.concatenate([p.trimesh() for p in solid])

    @functools.cached_property
    def points(self) -> np.ndarray:
        """(N_POINTS, 3) float32 surface points in the object's frame, seeded by the key (always the same;
        read-only)."""
        points, _ = trimesh.sample.sample_surface(self.mesh, N_POINTS, seed=zlib.crc32(self.key.encode()))
        points = np.asarray(points, np.float32)
        points.setflags(write=False)
        return points

    @functools.cached_property
    def part_masses(self) -> tuple[float, ...]:
        """The mass of each solid part: the thing's mass spread over them by the volume of their convex hulls
        (MuJoCo collides with those)."""
        volumes = np.array([p.trimesh().convex_hull.volume for p in self.parts if not p.visual])
        return tuple(self.mass * volumes / volumes.sum())

    @functools.cached_property
    def rest_z(self) -> float:
        """Height of the object's origin above the table when it rests in its own orientation."""
        return float(-self.mesh.bounds[0, 2])

    @functools.cached_property
    def half_xy(self) -> np.ndarray:
        """Half extents of the object's footprint about its origin, unrotated."""
        return np.abs(self.mesh.bounds[:, :2]).max(axis=0)

    @functools.cached_property
    def radius(self) -> float:
        """Radius of the object's footprint about its origin (any yaw)."""
        return float(np.linalg.norm(self.mesh.vertices[:, :2], axis=1).max())


def ring(inner: float, height: float, wall: float, segments: int, z0: float = 0.0) -> tuple[Part, ...]:
    """Box walls standing on a circle of ``inner`` radius from z0 to z0 + height: a hollow cylinder MuJoCo can
    collide with (meshes would be convexified)."""
    half_width = (inner + wall) * np.tan(np.pi / segments) + 1e-3  # a little overlap closes the corners
    walls = []
    for k in range(segments):
        angle = 2 * np.pi * k / segments
        centre = (inner + wall / 2) * np.array([np.cos(angle), np.sin(angle)])
        pos = (float(centre[0]), float(centre[1]), z0 + height / 2)
        walls.append(Part("box", (wall / 2, half_width, height / 2), pos, tuple(yaw_quat(angle))))
    return tuple(walls)


def tray(inner: tuple[float, float], height: float, wall: float, floor: float, z0: float = 0.0) -> tuple[Part, ...]:
    """An open box: four walls ``height`` tall from z0 around ``inner`` half extents (x, y), and a floor
    ``floor`` thick (none if 0)."""
    hx, hy = inner
    outer = (hx + wall, hy + wall)
    parts = [Part("box", (outer[0], outer[1], floor / 2), (0.0, 0.0, z0 + floor / 2))] if floor > 0 else []
    z = z0 + height / 2
    for sign in (-1, 1):
        parts.append(Part("box", (wall / 2, outer[1], height / 2), (sign * (hx + wall / 2), 0.0, z)))
        parts.append(Part("box", (hx, wall / 2, height / 2), (0.0, sign * (hy + wall / 2), z)))
    return tuple(parts)


def add_thing(
    spec: mujoco.MjSpec, thing: Thing, name: str, *, free: bool = True, parent: mujoco.MjsBody | None = None
) -> mujoco.MjsBody:
    """Add ``thing`` as body ``name`` (under ``parent``, default the world): an object with its mass spread over its
    solid parts by volume, on a free joint unless ``free`` is False (the caller adds its joints), or (mass 0) a
    static fixture, on a mocap body at the top level. Geoms are named ``name/<i>``."""
    fixture = thing.mass == 0
    body = (parent or spec.worldbody).add_body(name=name, mocap=fixture and parent is None)
    if free and not fixture:
        body.add_freejoint(name=f"{name}/free")
    if not fixture:
        masses = iter(thing.part_masses)
    contact = STATIC if fixture else DYNAMIC
    for i, part in enumerate(thing.parts):
        geom = body.add_geom(
            name=f"{name}/{i}",
            type=GEOM_TYPES[part.shape],
            pos=part.pos,
            quat=part.quat,
            rgba=part.rgba or thing.rgba,
            friction=FRICTION,
            condim=thing.condim,
            priority=thing.priority,
            solref=SOLREF,
            solmix=SOLMIX,
        )
        if part.shape == "mesh":
            spec.add_mesh(name=f"{name}/{i}", uservert=part.mesh.vertices.ravel(), userface=part.mesh.faces.ravel())
            geom.meshname = f"{name}/{i}"
        else:
            geom.size = np.pad(part.size, (0, 3 - len(part.size)))
        if part.visual:
            geom.contype = geom.conaffinity = 0
            geom.mass = 0.0
        else:
            geom.contype, geom.conaffinity = contact
            geom.mass = 0.0 if fixture else next(masses)
    return body
