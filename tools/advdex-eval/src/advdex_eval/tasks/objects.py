"""The object catalogue: every object and fixture of the tasks, built from trimesh primitives and procedural
shapes (no downloads). Sizes in metres, masses in kg; an object's origin is its centre unless said otherwise.

The grasp sets are disjoint: SEEN (training objects), UNSEEN_OBJECTS (other shapes), OMNISHARE_UNSEEN (novel
categories: fruits and cardboard boxes), DISTRACTORS (clutter of the unseen environments, never a target). Every
graspable object fits the gripper's 8 cm jaw across one of its sides and the DexH13's 15 cm grasp.
"""

from __future__ import annotations

import numpy as np
import trimesh

from advdex_eval.tasks.geometry import Part, Thing, euler_quat, ring, tray

ALONG_X = euler_quat(ry=np.pi / 2)  # turns a part's z axis onto x


def _rgba(r: float, g: float, b: float, a: float = 1.0) -> tuple[float, float, float, float]:
    return (r, g, b, a)


def _cone(radius: float, height: float) -> trimesh.Trimesh:
    mesh = trimesh.creation.cone(radius=radius, height=height, sections=24)
    return mesh.apply_translation([0.0, 0.0, -height / 3])  # origin at the centroid


def _hull(points) -> trimesh.Trimesh:
    return trimesh.convex.convex_hull(np.asarray(points, float))


def _apple(radius: float) -> trimesh.Trimesh:
    """A sphere flattened at the poles and widest a little above the middle."""
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=radius)
    z = mesh.vertices[:, 2] / radius
    mesh.vertices[:, :2] *= (1.0 + 0.08 * z)[:, None]
    mesh.vertices[:, 2] *= 0.86
    return mesh


def _banana(radius: float, bend: float, span: float, segments: int = 4) -> tuple[Part, ...]:
    """Capsules along an arc of radius ``bend`` over ``span`` radians, in the xy plane, centred on the origin."""
    angles = np.linspace(-span / 2, span / 2, segments + 1)
    points = bend * np.stack([np.sin(angles), np.cos(angles)], axis=1)
    points -= points.mean(axis=0)
    parts = []
    for a, b in zip(points[:-1], points[1:], strict=True):
        mid, d = (a + b) / 2, b - a
        quat = euler_quat(ry=np.pi / 2, rz=np.arctan2(d[1], d[0]))
        parts.append(Part("capsule", (radius, np.linalg.norm(d) / 2), (*mid, 0.0), quat))
    return tuple(parts)


def _gable(half: float, height: float, depth: float) -> trimesh.Trimesh:
    """A carton's triangular roof: a prism along y over [-depth, depth], base width 2 * half, from z = 0."""
    return _hull(
        [(x, y, 0.0) for x in (-half, half) for y in (-depth, depth)] + [(0.0, y, height) for y in (-depth, depth)]
    )


# --- training objects (grasp_single, grasp_multi: variant "default")
SEEN = (
    Thing("red_block", "red block", (Part("box", (0.025, 0.025, 0.025)),), 0.10, _rgba(0.85, 0.15, 0.12)),
    Thing("blue_can", "blue can", (Part("cylinder", (0.032, 0.05)),), 0.15, _rgba(0.15, 0.3, 0.8)),
    Thing("yellow_ball", "yellow ball", (Part("sphere", (0.035,)),), 0.06, _rgba(0.95, 0.8, 0.1)),
    Thing("orange_box", "orange box", (Part("box", (0.02, 0.03, 0.045)),), 0.12, _rgba(0.95, 0.5, 0.1)),
    Thing("green_marker", "green marker", (Part("capsule", (0.016, 0.04), quat=ALONG_X),), 0.06, _rgba(0.1, 0.6, 0.2)),
)

# --- other shapes (variant "unseen_objects")
UNSEEN_OBJECTS = (
    Thing(
        "white_mug",
        "white mug",
        (Part("cylinder", (0.035, 0.045)), Part("box", (0.008, 0.006, 0.028), (0.041, 0.0, 0.0))),
        0.20,
        _rgba(0.92, 0.92, 0.9),
    ),
    Thing("brown_cone", "brown cone", (Part("mesh", mesh=_cone(0.035, 0.08)),), 0.08, _rgba(0.5, 0.32, 0.18)),
    Thing(
        "teal_prism",
        "teal hexagonal prism",
        (Part("mesh", mesh=trimesh.creation.cylinder(radius=0.032, height=0.07, sections=6)),),
        0.12,
        _rgba(0.1, 0.55, 0.55),
    ),
    Thing(
        "grey_dumbbell",
        "grey dumbbell",
        (
            Part("capsule", (0.012, 0.04), quat=ALONG_X),
            Part("sphere", (0.025,), (-0.05, 0.0, 0.0)),
            Part("sphere", (0.025,), (0.05, 0.0, 0.0)),
        ),
        0.25,
        _rgba(0.45, 0.45, 0.48),
    ),
    Thing(
        "pink_pyramid",
        "pink pyramid",
        (Part("mesh", mesh=_hull([(x, y, -0.015) for x in (-0.03, 0.03) for y in (-0.03, 0.03)] + [(0, 0, 0.045)])),),
        0.09,
        _rgba(0.95, 0.45, 0.65),
    ),
)

# --- novel categories for the "OmniShare-Unseen"-like split (variant "omnishare_unseen")
_STEM = _rgba(0.35, 0.22, 0.1)
OMNISHARE_UNSEEN = (
    Thing(
        "apple",
        "apple",
        (Part("mesh", mesh=_apple(0.038)), Part("cylinder", (0.003, 0.008), (0.0, 0.0, 0.036), rgba=_STEM)),
        0.18,
        _rgba(0.75, 0.1, 0.1),
    ),
    Thing("banana", "banana", _banana(0.016, 0.09, 1.2), 0.12, _rgba(0.95, 0.85, 0.25)),
    Thing(
        "lemon",
        "lemon",
        (
            Part("ellipsoid", (0.04, 0.028, 0.028)),
            Part("sphere", (0.008,), (-0.037, 0.0, 0.0)),
            Part("sphere", (0.008,), (0.037, 0.0, 0.0)),
        ),
        0.11,
        _rgba(0.98, 0.9, 0.2),
    ),
    Thing(
        "pear",
        "pear",
        (
            Part("sphere", (0.033,), (0.0, 0.0, -0.012)),
            Part("sphere", (0.022,), (0.0, 0.0, 0.03)),
            Part("cylinder", (0.003, 0.008), (0.0, 0.0, 0.058), rgba=_STEM),
        ),
        0.17,
        _rgba(0.7, 0.8, 0.25),
    ),
    Thing(
        "cardboard_box",
        "cardboard box",
        (
            Part("box", (0.035, 0.05, 0.04)),
            Part("box", (0.0352, 0.008, 0.0402), rgba=_rgba(0.8, 0.72, 0.55), visual=True),  # tape
        ),
        0.15,
        _rgba(0.66, 0.5, 0.32),
    ),
    Thing(
        "milk_carton",
        "milk carton",
        (
            Part("box", (0.03, 0.03, 0.05), (0.0, 0.0, -0.01)),
            Part("mesh", (), (0.0, 0.0, 0.04), mesh=_gable(0.03, 0.025, 0.03)),
        ),
        0.20,
        _rgba(0.95, 0.95, 0.97),
    ),
)

# --- clutter of the unseen environments (variants "unseen_env", "hoi4d")
DISTRACTORS = (
    Thing("grey_plate", "grey plate", (Part("cylinder", (0.05, 0.006)),), 0.15, _rgba(0.6, 0.6, 0.62)),
    Thing("brown_book", "brown book", (Part("box", (0.07, 0.05, 0.012)),), 0.30, _rgba(0.4, 0.25, 0.15)),
    Thing("green_sponge", "green sponge", (Part("box", (0.045, 0.03, 0.015)),), 0.05, _rgba(0.3, 0.75, 0.3)),
    Thing("black_remote", "black remote", (Part("box", (0.02, 0.07, 0.01)),), 0.10, _rgba(0.08, 0.08, 0.09)),
)

GRASP_SETS = {"default": SEEN, "unseen_objects": UNSEEN_OBJECTS, "omnishare_unseen": OMNISHARE_UNSEEN}

# --- task objects and fixtures (fixtures: mass 0, static, origin at the bottom centre)
BOX_INNER, BOX_HEIGHT = (0.065, 0.075), 0.06  # inner half extents, wall height
BOX = Thing("box", "box", tray(BOX_INNER, BOX_HEIGHT, 0.006, 0.004), rgba=_rgba(0.55, 0.4, 0.25))
BASKET_INNER, BASKET_HEIGHT = (0.075, 0.095), 0.07
BASKET = Thing("basket", "basket", tray(BASKET_INNER, BASKET_HEIGHT, 0.006, 0.004), rgba=_rgba(0.3, 0.45, 0.6))
TOY_BOX_INNER, TOY_BOX_HEIGHT = (0.075, 0.095), 0.06  # the doll is 16 cm long
TOY_BOX = Thing("toy_box", "box", tray(TOY_BOX_INNER, TOY_BOX_HEIGHT, 0.006, 0.004), rgba=_rgba(0.75, 0.6, 0.35))

CUP_INNER, CUP_HEIGHT, CUP_WALL = 0.03, 0.09, 0.005
CUP = Thing(  # origin at the bottom centre
    "cup",
    "cup",
    (Part("cylinder", (CUP_INNER + CUP_WALL, 0.002), (0.0, 0.0, 0.002)), *ring(CUP_INNER, CUP_HEIGHT, CUP_WALL, 10)),
    0.08,
    _rgba(0.85, 0.85, 0.9),
)
BALL_RADIUS, N_BALLS = 0.007, 30
# "water": frictionless in every contact (condim 1 wins by priority), 1 constraint row per contact instead of 4
BALL = Thing("ball", "ball", (Part("sphere", (BALL_RADIUS,)),), 0.002, _rgba(0.2, 0.5, 0.95), condim=1, priority=1)
BOWL_INNER, BOWL_HEIGHT = 0.075, 0.045
BOWL = Thing(
    "bowl",
    "bowl",
    (Part("cylinder", (BOWL_INNER + 0.006, 0.002), (0.0, 0.0, 0.002)), *ring(BOWL_INNER, BOWL_HEIGHT, 0.006, 16)),
    rgba=_rgba(0.9, 0.9, 0.85),
)

CUBE = Thing("cube", "red cube", (Part("box", (0.025, 0.025, 0.025)),), 0.15, _rgba(0.8, 0.15, 0.12))
TARGET_RADIUS = 0.03
TARGET = Thing(
    "target",
    "green target",
    (Part("cylinder", (TARGET_RADIUS, 0.0005), (0, 0, 0.0005), visual=True),),
    rgba=_rgba(0.1, 0.7, 0.2),
)

BOTTLE = Thing(  # origin at the bottom centre, 18 cm tall
    "bottle",
    "green bottle",
    (
        Part("cylinder", (0.03, 0.06), (0.0, 0.0, 0.06)),
        Part("cylinder", (0.02, 0.01), (0.0, 0.0, 0.13)),
        Part("cylinder", (0.013, 0.02), (0.0, 0.0, 0.16)),
    ),
    0.20,
    _rgba(0.15, 0.55, 0.3),
)
RACK_TOP, RACK_INNER, RACK_RIM = 0.06, 0.06, 0.015  # platform height, inner half size, rim height
RACK = Thing(
    "rack",
    "rack",
    (
        Part("box", (RACK_INNER + 0.006, RACK_INNER + 0.006, RACK_TOP / 2), (0.0, 0.0, RACK_TOP / 2)),
        *tray((RACK_INNER, RACK_INNER), RACK_RIM, 0.006, 0.0, z0=RACK_TOP),
    ),
    rgba=_rgba(0.35, 0.3, 0.28),
)
AREA_HALF = 0.05
AREA = Thing(
    "area",
    "blue area",
    (Part("box", (AREA_HALF, AREA_HALF, 0.0005), (0, 0, 0.0005), visual=True),),
    rgba=_rgba(0.2, 0.35, 0.9),
)

_SKIN, _CLOTH = _rgba(0.95, 0.8, 0.68), _rgba(0.8, 0.2, 0.35)
DOLL = Thing(  # lying on its back, head toward +x; all parts touch z = -0.012
    "doll",
    "doll",
    (
        Part("box", (0.03, 0.02, 0.012), rgba=_CLOTH),
        Part("sphere", (0.02,), (0.05, 0.0, 0.008), rgba=_SKIN),
        Part("capsule", (0.007, 0.02), (0.005, 0.03, -0.005), ALONG_X, rgba=_SKIN),
        Part("capsule", (0.007, 0.02), (0.005, -0.03, -0.005), ALONG_X, rgba=_SKIN),
        Part("capsule", (0.009, 0.025), (-0.058, 0.011, -0.003), ALONG_X, rgba=_rgba(0.2, 0.25, 0.6)),
        Part("capsule", (0.009, 0.025), (-0.058, -0.011, -0.003), ALONG_X, rgba=_rgba(0.2, 0.25, 0.6)),
    ),
    0.12,
)

BUTTON_TRAVEL, BUTTON_STIFFNESS, BUTTON_PRELOAD = 0.01, 200.0, 0.002  # m, N/m, m of spring compression at rest
HOUSING = Thing(
    "housing", "button housing", (Part("box", (0.03, 0.03, 0.015), (0.0, 0.0, 0.015)),), rgba=_rgba(0.25, 0.25, 0.27)
)
CAP = Thing("cap", "red button", (Part("cylinder", (0.015, 0.006)),), 0.01, _rgba(0.85, 0.1, 0.1))
CAP_Z = 0.03 + BUTTON_TRAVEL + 0.001 + 0.006  # cap centre above the housing's bottom when up

# 14 cm long, so that the stick's 17 cm shaft reaches through it; 1.4 cm wide and high, narrower than any finger;
# at either end a lead-in, walls flaring to 3.8 cm over 2 cm (a chamfered entrance), that guides a tip within
# 1.2 cm of the channel's line into it
TUNNEL_HALF_LENGTH, TUNNEL_INNER = 0.07, 0.007
LEAD_IN_LENGTH, LEAD_IN_FLARE = 0.02, 0.012


def _lead_in(side: float, end: float) -> Part:
    """One wall of a lead-in: from the channel's wall at its ``end`` (+-1) out on ``side`` (+-1)."""
    angle = np.arctan2(LEAD_IN_FLARE, LEAD_IN_LENGTH)
    half = np.hypot(LEAD_IN_FLARE, LEAD_IN_LENGTH) / 2
    centre = (side * (TUNNEL_INNER + LEAD_IN_FLARE / 2 + 0.0025), end * (TUNNEL_HALF_LENGTH + LEAD_IN_LENGTH / 2))
    return Part("box", (0.0025, half, TUNNEL_INNER), (*centre, TUNNEL_INNER), euler_quat(rz=-side * end * angle))


TUNNEL = Thing(
    "slot",
    "slot",
    (
        Part("box", (0.005, TUNNEL_HALF_LENGTH, TUNNEL_INNER), (TUNNEL_INNER + 0.005, 0.0, TUNNEL_INNER)),
        Part("box", (0.005, TUNNEL_HALF_LENGTH, TUNNEL_INNER), (-TUNNEL_INNER - 0.005, 0.0, TUNNEL_INNER)),
        Part("box", (TUNNEL_INNER + 0.01, TUNNEL_HALF_LENGTH, 0.005), (0.0, 0.0, 2 * TUNNEL_INNER + 0.005)),
        *(_lead_in(side, end) for side in (1, -1) for end in (1, -1)),
    ),
    rgba=_rgba(0.5, 0.5, 0.55),
)
BAR_HALF = (0.005, 0.03, 0.005)
BAR = Thing("bar", "metal bar", (Part("box", BAR_HALF),), 0.05, _rgba(0.75, 0.7, 0.3))  # steel
# The stick: a 1 cm square shaft 17 cm long, along the stick's +y, from one end of a crossbar handle (10 cm across,
# 2.5 cm thick, 3 cm high), both lying on the table: an L. A hand pinches the handle's front and back faces, its
# thumb in front beside the shaft, its fingertips clear of the table; the 1 cm shaft alone, lying flat, was lower
# than any fingertip reaches (it rolled in the pinch). The origin is the middle of the footprint, at the shaft's
# axis height.
STICK_SHAFT = Part("box", (0.005, 0.085, 0.005), (0.045, 0.0125, 0.0))
STICK_HANDLE = Part("box", (0.05, 0.0125, 0.015), (0.0, -0.085, 0.01), rgba=_rgba(0.25, 0.25, 0.28))
STICK = Thing("stick", "stick", (STICK_SHAFT, STICK_HANDLE), 0.08, _rgba(0.6, 0.45, 0.25))

CATALOGUE = {
    t.key: t
    for t in (
        *SEEN,
        *UNSEEN_OBJECTS,
        *OMNISHARE_UNSEEN,
        *DISTRACTORS,
        BOX,
        BASKET,
        TOY_BOX,
        CUP,
        BALL,
        BOWL,
        CUBE,
        TARGET,
    )
    + (BOTTLE, RACK, AREA, DOLL, HOUSING, CAP, TUNNEL, BAR, STICK)
}
