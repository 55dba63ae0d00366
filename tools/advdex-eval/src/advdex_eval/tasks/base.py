"""Scene building blocks the tasks share: object geometry (trimesh parts <-> MuJoCo geoms, hollow receptacles from
box walls), the scene (table, lights, camera "main", appearance per variant, the hand at its home pose), state
helpers for success tests, and the workspace regions with collision-free placement (docs/tasks.md).

World frame: z up, table top at z = 0, the hand starts above the near edge of the table and faces +x; +y is the
hand's left. The workspace in front of it is split into 4 regions (quadrants): region = 2 * depth + side, depth 0
near / 1 far (x), side 0 right / 1 left (y).
"""

from __future__ import annotations

import functools
import json
import zlib
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments import get_embodiment
from advdex_common.embodiments.base import wrist_to_jaas
from advdex_common.errors import InputError
from advdex_eval.sim import EMBODIMENTS, WRIST_WELD, HandModel, hand_options, hand_spec
from advdex_eval.sim.render import set_quality

HAND_PREFIX = "right/"
META = "advdex_task"  # the custom text that carries the build's choices to reset
HOME_KEY = "home"
VARIANTS = ("default", "unseen_objects", "unseen_env", "omnishare_unseen", "hoi4d")
ENV_VARIANTS = ("default", "unseen_env", "hoi4d")  # the variants that change the environment only
N_REGIONS = 4
WORKSPACE = (np.array([0.0, -0.22]), np.array([0.36, 0.22]))  # xy bounds of the 4 regions
TABLE = (np.array([-0.30, -0.36]), np.array([0.54, 0.36]))  # xy bounds of the table top
FLOOR_Z = -0.75
# Home: the canonical wrist (MANO J0) 12 cm behind the workspace, 22 cm up, palm down, fingers along +x (canonical
# -X), thumb side +y (canonical +Z); the same JAAS wrist pose for every embodiment.
HOME_ROTATION = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
HOME_POSITION = np.array([-0.12, 0.0, 0.22])
SETTLE_S = 0.3  # reset lets the placed objects settle this long (hand held at home), then sets time to 0
N_POINTS = 1024  # surface points per object
# Contact bits: dynamic geoms (objects, hand) collide with everything; static ones (table, floor, fixtures on
# mocap bodies) only with dynamic ones, so that a fixture resting on the table costs no contacts.
DYNAMIC, STATIC = (1, 1), (2, 1)  # (contype, conaffinity)
FRICTION = (0.8, 0.005, 0.0001)
# Stiff contacts on the objects' side: MuJoCo's default (0.02 s) lets a light object squeezed by 40 N sink
# 1.5 cm into the gripper's pads; 0.004 s (2 physics steps, the shortest it allows) keeps it to 2 mm. The
# large solmix makes these win over the other geom's (hands keep their own friction and condim).
SOLREF, SOLMIX = (0.004, 1.0), 100.0
CAMERA_POS, CAMERA_TARGET, CAMERA_FOVY = np.array([0.68, 0.0, 0.52]), np.array([0.14, 0.0, 0.04]), 50.0
_GEOM = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


# ----------------------------------------------------------------------------------------------- geometry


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
            type=_GEOM[part.shape],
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


# ----------------------------------------------------------------------------------------------- environment


@dataclass(frozen=True)
class Look:
    """An environment's appearance: table texture (builtin, two colours, repeats), the key light, the camera's
    offset from its nominal pose (dx, dy, dz metres; dyaw, dpitch degrees), how many distractor objects, and the
    human hand's possible skin tones (sim.SKIN_TONES indices)."""

    table: tuple[tuple[float, float, float], tuple[float, float, float]]
    texture: str
    texrepeat: tuple[float, float]
    light_dir: tuple[float, float, float]
    light_diffuse: tuple[float, float, float]
    ambient: tuple[float, float, float]
    camera_shift: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    distractors: int = 0
    skin_tones: tuple[int, ...] = (0,)


LOOKS = {
    "default": Look(
        ((0.62, 0.48, 0.34), (0.57, 0.44, 0.31)), "checker", (6, 5), (0.2, 0.1, -1.0), (0.75,) * 3, (0.3,) * 3
    ),
    "unseen_env": Look(
        ((0.22, 0.28, 0.36), (0.32, 0.38, 0.46)),
        "checker",
        (14, 12),
        (-0.5, 0.4, -0.8),
        (0.85, 0.80, 0.65),
        (0.22, 0.22, 0.26),
        camera_shift=(0.03, -0.04, 0.02, 4.0, -3.0),
        distractors=2,
    ),
    "hoi4d": Look(
        ((0.86, 0.86, 0.84), (0.55, 0.56, 0.58)),
        "gradient",
        (1, 1),
        (0.5, -0.3, -0.9),
        (0.95, 0.88, 0.78),
        (0.35, 0.33, 0.30),
        camera_shift=(-0.04, 0.05, 0.04, -5.0, 4.0),
        distractors=2,
        skin_tones=(1, 2, 3),
    ),
}
LOOKS["unseen_objects"] = LOOKS["omnishare_unseen"] = LOOKS["default"]


def camera_pose(shift: tuple[float, float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Position and quaternion of camera "main": at CAMERA_POS looking at CAMERA_TARGET, then shifted by
    (dx, dy, dz) and turned by (dyaw, dpitch) degrees. MuJoCo cameras look along their -z with +y up."""
    forward = CAMERA_TARGET - CAMERA_POS
    yaw = np.arctan2(forward[1], forward[0]) + np.radians(shift[3])
    pitch = np.arctan2(forward[2], np.linalg.norm(forward[:2])) + np.radians(shift[4])
    forward = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    quat = Rotation.from_matrix(np.column_stack([right, up, -forward])).as_quat(scalar_first=True)
    return CAMERA_POS + shift[:3], quat


def home_native(embodiment: str) -> np.ndarray:
    """The embodiment's native vector at the home pose: HOME wrist, fingers at their JAAS rest (open)."""
    emb = get_embodiment(embodiment)
    hand = np.zeros(jaas.HAND_DIM)
    hand[jaas.WRIST] = wrist_to_jaas(HOME_ROTATION, HOME_POSITION)
    native, _ = emb.hand_from_jaas(np.where(emb.hand_mask("right"), hand, 0.0), "right")
    return np.asarray(native, np.float64)


class Scene:
    """A task's MjSpec while it is built: table, floor, lights and camera "main" of the variant's look; the
    task adds its objects (``add``) and records its choices in ``meta``; ``finish`` attaches the hand and stores
    the home keyframe."""

    def __init__(self, task: str, variant: str, image_size: int, rng: np.random.Generator):
        self.look, self.rng = LOOKS[variant], rng
        self.meta: dict = {"task": task, "variant": variant, "things": {}, "distractors": []}
        self.spec = spec = mujoco.MjSpec()
        spec.modelname = task
        hand_options(spec)
        spec.visual.global_.offwidth = spec.visual.global_.offheight = image_size
        set_quality(spec.visual.quality)
        spec.visual.headlight.ambient = self.look.ambient
        spec.visual.headlight.diffuse = (0.25, 0.25, 0.25)
        builtin = {"checker": mujoco.mjtBuiltin.mjBUILTIN_CHECKER, "gradient": mujoco.mjtBuiltin.mjBUILTIN_GRADIENT}
        spec.add_texture(
            name="table",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=builtin[self.look.texture],
            rgb1=self.look.table[0],
            rgb2=self.look.table[1],
            width=256,
            height=256,
        )
        material = spec.add_material(name="table", texrepeat=self.look.texrepeat, specular=0.1)
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "table"
        world = spec.worldbody
        lo, hi = TABLE
        table = world.add_geom(name="table", type=_GEOM["box"], material="table", friction=FRICTION)
        table.size, table.pos = [*(hi - lo) / 2, 0.02], [*(hi + lo) / 2, -0.02]
        floor = world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], rgba=[0.3] * 3 + [1])
        floor.pos = [0, 0, FLOOR_Z]
        for geom in (table, floor):
            geom.contype, geom.conaffinity = STATIC
        direction = np.asarray(self.look.light_dir) / np.linalg.norm(self.look.light_dir)
        world.add_light(
            name="key",
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
            pos=-direction * 1.5,
            dir=direction,
            diffuse=self.look.light_diffuse,
            specular=(0.2, 0.2, 0.2),
            castshadow=True,
        )
        pos, quat = camera_pose(self.look.camera_shift)
        world.add_camera(name="main", pos=pos, quat=quat, fovy=CAMERA_FOVY)

    def add(self, thing: Thing, name: str | None = None, **kwargs) -> mujoco.MjsBody:
        """Add a catalogue thing as body ``name`` (default: its key; see add_thing) and remember which it is."""
        name = name or thing.key
        self.meta["things"][name] = thing.key
        return add_thing(self.spec, thing, name, **kwargs)

    def finish(self, embodiment: str) -> mujoco.MjSpec:
        """The hand under HAND_PREFIX (skin tone drawn from the look, for every embodiment alike), the meta text,
        and the keyframe "home": hand at home_native, everything else at its default pose."""
        if embodiment not in EMBODIMENTS:
            raise InputError(f"unknown embodiment {embodiment!r}; expected one of {', '.join(EMBODIMENTS)}")
        tones = self.look.skin_tones
        tone = int(tones[int(self.rng.random() * len(tones))])  # one draw whatever the look
        hand = hand_spec(embodiment, "right", tone if embodiment == "mano" else 0)
        self.spec.attach(hand, prefix=HAND_PREFIX, frame=self.spec.worldbody.add_frame())
        self.meta["skin_tone"] = tone if embodiment == "mano" else None
        self.spec.add_text(name=META, data=json.dumps(self.meta))
        model = self.spec.compile()
        data = mujoco.MjData(model)
        HandModel(model, embodiment, "right", HAND_PREFIX).set_native(data, home_native(embodiment))
        self.spec.add_key(
            name=HOME_KEY, qpos=data.qpos, mpos=data.mocap_pos.ravel(), mquat=data.mocap_quat.ravel(), ctrl=data.ctrl
        )
        return self.spec


def read_meta(model: mujoco.MjModel) -> dict:
    """The build's choices (Scene.meta) stored in the model."""
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, META)
    if index < 0:
        raise InputError(f"the model has no text {META!r}: it was not built by a task")
    start = model.text_adr[index]
    return json.loads(bytes(model.text_data[start : start + model.text_size[index] - 1]).decode())


# ----------------------------------------------------------------------------------------------- state helpers


def body_id(model: mujoco.MjModel, name: str) -> int:
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if index < 0:
        raise InputError(f"the model has no body {name!r}")
    return index


def set_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
    """Teleport body ``name``: a mocap fixture or a free object (its velocity zeroed)."""
    index = body_id(model, name)
    mocap = model.body_mocapid[index]
    if mocap >= 0:
        data.mocap_pos[mocap], data.mocap_quat[mocap] = pos, quat
        return
    joint = model.body_jntadr[index]
    if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise InputError(f"body {name!r} is neither a mocap fixture nor a free object")
    qpos, qvel = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[qpos : qpos + 3], data.qpos[qpos + 3 : qpos + 7] = pos, quat
    data.qvel[qvel : qvel + 6] = 0.0


def pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """(7,) position + quaternion (w-first) of body ``name`` in the world (after mj_forward / mj_step)."""
    index = body_id(model, name)
    return np.concatenate([data.xpos[index], data.xquat[index]])


def tilt(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """Angle (degrees) between the body's z axis and the world's."""
    return float(np.degrees(np.arccos(np.clip(data.xmat[body_id(model, name)][8], -1.0, 1.0))))


def speed(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """Linear speed (m/s) of a free body."""
    dof = model.jnt_dofadr[model.body_jntadr[body_id(model, name)]]
    return float(np.linalg.norm(data.qvel[dof : dof + 3]))


def hand_bodies(model: mujoco.MjModel) -> np.ndarray:
    """(nbody,) bool: the bodies of the hand (the tree welded to the wrist target)."""
    weld = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, HAND_PREFIX + WRIST_WELD)
    return model.body_rootid == model.body_rootid[model.eq_obj2id[weld]]


def touching(model: mujoco.MjModel, data: mujoco.MjData, name: str, others: np.ndarray) -> bool:
    """Whether body ``name`` is in contact with any body flagged in ``others`` ((nbody,) bool)."""
    n = data.ncon
    if n == 0:
        return False
    bodies = model.geom_bodyid[np.stack([data.contact.geom1[:n], data.contact.geom2[:n]])]
    index = body_id(model, name)
    return bool(np.any((bodies[0] == index) & others[bodies[1]]) or np.any((bodies[1] == index) & others[bodies[0]]))


def support(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """The normal force (N) the world's static geoms (the table, fixtures on the world body) exert on body
    ``name``, summed over the active contacts between them."""
    index, total, wrench = body_id(model, name), 0.0, np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        bodies = {int(model.geom_bodyid[contact.geom1]), int(model.geom_bodyid[contact.geom2])}
        if bodies == {index, 0} and contact.efc_address >= 0:
            mujoco.mj_contactForce(model, data, i, wrench)
            total += wrench[0]
    return total


def held(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> bool:
    """Whether the hand touches body ``name``."""
    return touching(model, data, name, hand_bodies(model))


def in_tray(xyz: np.ndarray, tray_pose: np.ndarray, inner: tuple[float, float], height: float) -> tuple[bool, str]:
    """Whether a point (an object's centre) is inside an open box at ``tray_pose`` (7,) with ``inner`` half
    extents and walls ``height`` tall: within the inner walls and below the rim. Says where it is otherwise."""
    inverse, local = np.empty(4), np.empty(3)  # MuJoCo's quaternion functions: checked at every control step
    mujoco.mju_negQuat(inverse, tray_pose[3:])
    mujoco.mju_rotVecQuat(local, np.asarray(xyz, np.float64) - tray_pose[:3], inverse)
    outside = np.abs(local[:2]) - inner
    if np.any(outside > 0):
        return False, f"{100 * outside.max():.1f} cm outside its walls"
    if local[2] > height:
        return False, f"{100 * (local[2] - height):.1f} cm above its rim"
    return True, ""


# ----------------------------------------------------------------------------------------------- regions


def region_bounds(region: int) -> tuple[np.ndarray, np.ndarray]:
    """xy bounds of a workspace region: 2 * depth + side (depth 0 near, 1 far; side 0 right (-y), 1 left)."""
    lo, hi = WORKSPACE
    half = (hi - lo) / 2
    corner = lo + half * np.array([region // 2, region % 2])
    return corner, corner + half


def region_centre(region: int) -> np.ndarray:
    lo, hi = region_bounds(region)
    return (lo + hi) / 2


class Layout:
    """Places footprints (axis-aligned xy rectangles) on the table without overlaps, drawing from ``rng``."""

    def __init__(self, rng: np.random.Generator, gap: float = 0.01):
        self.rng, self.gap, self.taken = rng, gap, []

    def free(self, centre: np.ndarray, half: np.ndarray) -> bool:
        lo, hi = centre - half, centre + half
        if np.any(lo < TABLE[0] + 0.02) or np.any(hi > TABLE[1] - 0.02):
            return False
        return all(np.any(lo >= t_hi + self.gap) or np.any(hi <= t_lo - self.gap) for t_lo, t_hi in self.taken)

    def reserve(self, centre, half) -> np.ndarray:
        centre, half = np.asarray(centre, float), np.broadcast_to(np.asarray(half, float), 2)
        self.taken.append((centre - half, centre + half))
        return centre

    def sample(self, lo, hi, half, away: tuple | None = None, tries: int = 1000) -> np.ndarray:
        """A centre uniform in [lo, hi] whose footprint (half extents ``half``) is on the table and free, and at
        least ``away[1]`` from the point ``away[0]`` if given."""
        half = np.broadcast_to(np.asarray(half, float), 2)
        for _ in range(tries):
            centre = self.rng.uniform(lo, hi)
            if self.free(centre, half) and (away is None or np.linalg.norm(centre - away[0]) >= away[1]):
                return self.reserve(centre, half)
        raise RuntimeError(f"no free place for a {2 * half} m footprint in {lo}..{hi}")

    def in_region(self, region: int, radius: float, away: tuple | None = None) -> np.ndarray:
        """A centre in ``region`` for an object of footprint ``radius`` (any yaw)."""
        return self.sample(*region_bounds(region), radius, away)

    def near_centre(self, region: int, half, jitter: float = 0.008) -> np.ndarray:
        """A centre within ``jitter`` of the region's centre (fixtures)."""
        centre = region_centre(region)
        return self.sample(centre - jitter, centre + jitter, half)
