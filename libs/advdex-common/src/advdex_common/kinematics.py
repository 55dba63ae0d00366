"""Forward kinematics of the canonical hand: a JAAS hand (54 numbers) -> its 21 keypoints, in metres.

The canonical hand is the MANO mean-shape template (advdex_common.skeleton), the left hand its mirror image. The
chain is exactly MANO's linear-blend-skinning joint chain, with no per-joint rest rotations: with template joints
J, wrist position t and rotation R,

    G_wrist = R,  G_j = G_parent(j) @ R_j,  p_wrist = t,  p_j = p_parent + G_parent @ (J_j - J_parent),

R_j being joint j's intrinsic-XYZ Euler rotation; a fingertip is carried by its finger's last joint. The left
JAAS slots hold the left hand's own parameters (MANO left-hand data as given), so the same formula applies with
the mirrored template. See docs/kinematics.md.
"""

from __future__ import annotations

import functools
import re

import numpy as np

from advdex_common import jaas, rotations
from advdex_common.description import Geom, Joint, KinematicTree, Link
from advdex_common.errors import InputError
from advdex_common.skeleton import check_side, mano_template

KEYPOINT_NAMES: tuple[str, ...] = mano_template().keypoint_names
KEYPOINT_FINGER: tuple[str, ...] = tuple(re.match(r"[a-z]+", name).group() for name in KEYPOINT_NAMES)
_DEPTHS = 3  # joints per finger


def _finger_points(finger: str) -> tuple[str, ...]:
    """Template points carried along one finger: its three joints' positions, then its tip."""
    return (f"{finger}1", f"{finger}2", f"{finger}3", f"{finger}_tip")


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


@functools.cache
def _chain(side: str) -> tuple[np.ndarray, np.ndarray]:
    """Per-finger offsets in JAAS finger order: each finger's first joint from the wrist (5, 3), and each next
    point from the joint that carries it (5, 3 depths, 3)."""
    template = mano_template()
    names = template.joint_names16 + template.tip_names
    points = dict(zip(names, np.concatenate([template.joints(side), template.tip_points(side)]), strict=True))
    chains = np.array([[points[name] for name in _finger_points(finger)] for finger in jaas.FINGERS])
    return _read_only(chains[:, 0] - points["wrist"]), _read_only(np.diff(chains, axis=1))


def check_shape(x, size: int, what: str) -> None:
    """InputError unless ``x`` has shape [..., size]."""
    if x.ndim == 0 or x.shape[-1] != size:
        raise InputError(f"{what} must have shape [..., {size}], got {tuple(x.shape)}")


class NumpyArrays(rotations.NumpyArrays):
    """The array functions of the forward kinematics, for numpy arrays (advdex_policy.kinematics has their torch
    twins)."""

    @staticmethod
    def constant(values: np.ndarray, like: np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=like.dtype)

    @staticmethod
    def permute(x, axes: tuple[int, ...]):
        return np.ascontiguousarray(np.transpose(x, axes))


# The FK below keeps each rotation as its 3 column arrays, each (3 rows, fingers, N), and turns them one axis
# at a time, so that every step is a few elementwise products over long contiguous rows of the batch: several
# times faster on a CPU than building every joint's 3x3 matrix and multiplying batches of them.


def _turn(columns: list, axis: int, cos, sin) -> None:
    """columns <- columns @ R_axis(angle) in place of the list (rotation about the frame's own axis)."""
    i, j = (axis + 1) % 3, (axis + 2) % 3
    ci, cj = columns[i], columns[j]
    columns[i] = ci * cos + cj * sin
    columns[j] = cj * cos - ci * sin


def _carry(position, columns: list, offset):
    """position + (columns as a matrix) @ offset, offset as (3 components, fingers, 1)."""
    return position + columns[0] * offset[0] + columns[1] * offset[1] + columns[2] * offset[2]


def forward_kinematics(hands, side: str, xp):
    """JAAS hands (N, 54) -> keypoints (N, 21, 3) of the given side, with the array functions ``xp``
    (NumpyArrays, or advdex_policy.kinematics' for tensors). Each joint's intrinsic XYZ rotation is applied as
    its three axis rotations in turn, x then y then z, as in the URDF."""
    rows = xp.permute(hands, (1, 0))  # (54, N): one transpose, then every slot is a contiguous row
    base, steps = _chain(side)
    base = xp.constant(base.T[..., None], hands)  # (3 components, fingers, 1)
    steps = xp.constant(steps.transpose(1, 2, 0)[..., None], hands)  # per depth
    wrist = rotations.r6d_to_matrix.kernel(hands[:, jaas.WRIST_R6D], xp)
    columns = list(xp.permute(wrist, (2, 1, 0))[:, :, None, :])  # column j: (3 rows, 1, N)
    angles = rows[jaas.FINGER_JOINTS].reshape(len(jaas.FINGERS), _DEPTHS, 3, len(hands))
    cos, sin = xp.cos(angles), xp.sin(angles)
    wrist_t = rows[jaas.WRIST_T]
    position = _carry(wrist_t[:, None, :], columns, base)  # each finger's first joint, (3, fingers, N)
    along_fingers = [position]
    for depth in range(_DEPTHS):
        for axis in range(3):
            _turn(columns, axis, cos[:, depth, axis], sin[:, depth, axis])
        position = _carry(position, columns, steps[depth])
        along_fingers.append(position)
    fingers = xp.stack(along_fingers, 2).reshape(3, len(KEYPOINT_NAMES) - 1, len(hands))  # (3, fingers * 4, N)
    by_component = xp.cat([wrist_t[:, None, :], fingers], 1)  # the keypoints, transposed
    return xp.permute(by_component, (2, 1, 0))


def hand_keypoints(hand, side: str = "right") -> np.ndarray:
    """JAAS hand [..., 54] -> keypoints [..., 21, 3] (metres, KEYPOINT_NAMES order) of the given side, computed
    in float64 and returned in the input's float dtype (float64 for non-float input)."""
    check_side(side)
    hand = np.asarray(hand)
    check_shape(hand, jaas.HAND_DIM, "JAAS hand")
    out_dtype = hand.dtype if np.issubdtype(hand.dtype, np.floating) else np.dtype(np.float64)
    flat = hand.astype(np.float64).reshape(-1, jaas.HAND_DIM)
    keypoints = forward_kinematics(flat, side, NumpyArrays)
    return keypoints.reshape(*hand.shape[:-1], len(KEYPOINT_NAMES), 3).astype(out_dtype, copy=False)


def jaas_keypoints(vector) -> np.ndarray:
    """JAAS vector [..., 108] -> keypoints [..., 2, 21, 3] of [right, left] (as hand_keypoints)."""
    vector = np.asarray(vector)
    check_shape(vector, jaas.JAAS_DIM, "JAAS vector")
    return np.stack([hand_keypoints(vector[..., jaas.hand_slice(side)], side) for side in jaas.HANDS], -3)


def reached_keypoints(mask, xp):
    """A boolean JAAS mask [..., 108] -> keypoint validity [..., 2, 21], with the array functions ``xp``."""
    hands = mask.reshape(*mask.shape[:-1], len(jaas.HANDS), jaas.HAND_DIM)
    wrist = hands[..., jaas.WRIST].all(-1)
    joint = hands[..., jaas.FINGER_JOINTS].reshape(*hands.shape[:-1], len(jaas.FINGERS), _DEPTHS, 3).any(-1)
    reached = [xp.ones_like(joint[..., 0])]
    for depth in range(_DEPTHS):
        reached.append(reached[-1] & joint[..., depth])
    fingers = xp.stack(reached, -1) & wrist[..., None, None]  # (..., 2, 5 fingers, 4 points)
    return xp.cat([wrist[..., None], fingers.reshape(*fingers.shape[:-2], -1)], -1)


def keypoint_mask(mask) -> np.ndarray:
    """JAAS mask [..., 108] -> keypoint validity [..., 2, 21] (bool).

    A keypoint is valid iff all 9 wrist slots of its hand are active and every finger joint on its chain (the
    joints before it, from the wrist) is active, a joint counting as active when any of its 3 Euler slots is."""
    mask = np.asarray(mask, bool)
    check_shape(mask, jaas.JAAS_DIM, "JAAS mask")
    return reached_keypoints(mask, NumpyArrays)


MIRROR_POINT = _read_only(np.array([-1.0, 1.0, 1.0]))
# Conjugating by M = diag(-1, 1, 1): t -> M t; R -> M R M flips R10, R20, R01 (and R02); Euler (a, b, c) ->
# (a, -b, -c).
MIRROR_HAND = _read_only(
    np.concatenate([MIRROR_POINT, [1, -1, -1, -1, 1, 1], np.tile([1.0, -1.0, -1.0], len(jaas.JOINTS))])
)


def _signed(x, signs: np.ndarray) -> np.ndarray:
    x = np.asarray(x)
    return (x * signs).astype(x.dtype if np.issubdtype(x.dtype, np.floating) else np.float64)


def mirror_hand(hand) -> np.ndarray:
    """A JAAS hand [..., 54] of one side -> the mirror-image hand of the other side.

    Mirroring is x -> -x (M = diag(-1, 1, 1)): wrist t -> M t, R -> M R M, each joint's Euler (a, b, c) ->
    (a, -b, -c); so ``hand_keypoints(mirror_hand(h), "left") == mirror_points(hand_keypoints(h, "right"))``."""
    hand = np.asarray(hand)
    check_shape(hand, jaas.HAND_DIM, "JAAS hand")
    return _signed(hand, MIRROR_HAND)


def mirror_points(points) -> np.ndarray:
    """Points [..., 3] mirrored x -> -x."""
    points = np.asarray(points)
    check_shape(points, 3, "points")
    return _signed(points, MIRROR_POINT)


# --- the canonical hand as a kinematic tree (URDF for pytorch-kinematics, later MuJoCo) ---------------------

_PALM_MASS = 0.3  # kg; with the phalanges about 0.4 kg, a typical adult hand
_PHALANX_MASS = {"thumb": (0.02, 0.012, 0.007)}  # kg per joint link, proximal to distal
_FINGER_PHALANX_MASS = (0.012, 0.007, 0.005)
_PHALANX_RADIUS = {"thumb": (0.011, 0.0095, 0.0085)}  # m
_FINGER_PHALANX_RADIUS = (0.0095, 0.0085, 0.0075)
_PALM_THICKNESS = 0.025  # m
_JOINT_DYNAMICS = {"effort": 1.0, "velocity": 6.0, "damping": 0.02, "armature": 0.0005}  # assumed, SI units

# Anatomical ranges (radians) of the right hand's joints about the canonical axes: per joint, (lower, upper) of x
# (twist), y (abduction, + toward the thumb side) and z (flexion, + toward the palm). Index to pinky flex about z;
# the thumb lies in the palm plane (x-z) pointing about 45 degrees between -X and +Z, so its flexion mixes x and z
# and its sweep across the palm toward the fingers is a negative y rotation: its ranges are wider. They cover the
# poses the shipped robot mappings produce (e.g. DexH13's thumb sweep to thumb.mcp.y = -1.57). A left hand's
# ranges are mirrored: x as is, y and z negated (Euler (a, b, c) -> (a, -b, -c)).
JOINT_RANGES: dict[str, tuple[tuple[float, float], ...]] = {
    "thumb.cmc": ((-1.0, 1.0), (-0.8, 0.8), (-0.6, 1.6)),
    "thumb.mcp": ((-0.6, 0.6), (-1.6, 0.6), (-0.4, 1.2)),
    "thumb.ip": ((-0.4, 0.4), (-1.6, 0.4), (-0.4, 1.2)),
    **{
        f"{finger}.{joint}": ranges
        for finger in jaas.FINGERS[1:]
        for joint, ranges in (
            ("mcp", ((-0.2, 0.2), (-0.4, 0.4), (-0.3, 1.6))),
            ("pip", ((-0.2, 0.2), (-0.2, 0.2), (-0.1, 1.8))),
            ("dip", ((-0.2, 0.2), (-0.2, 0.2), (-0.2, 1.6))),
        )
    },
}
# Link pairs (not parent and child) whose geoms overlap in the flat pose: the palm box reaches the middle
# finger's knuckle, past the shorter pinky's, so the pinky's middle phalanx starts inside it.
_OVERLAPPING = (("wrist", "pinky2"),)


def _palm(side: str) -> Geom:
    """A box from the wrist joint to the four knuckles, axis-aligned with the canonical frame."""
    base, _ = _chain(side)
    knuckles = base[1:]  # index, middle, ring, pinky
    low, high = np.minimum(knuckles.min(0), 0.0), np.maximum(knuckles.max(0), 0.0)
    centre = (low + high) / 2
    size = high - low + np.array([0.0, 0.0, 2 * _FINGER_PHALANX_RADIUS[0]])
    size[1] = _PALM_THICKNESS
    return Geom("box", tuple(map(float, size)), tuple(map(float, centre)))


@functools.cache
def canonical_hand_description(side: str = "right") -> KinematicTree:
    """The canonical hand as a kinematic tree rooted at the wrist frame (J0, canonical axes; the floating wrist is
    handled outside). Each 3-DoF JAAS joint is three revolute joints about x, y, z in that order (= intrinsic
    XYZ), named like ``index_mcp_x``, limited to JOINT_RANGES; the link after the z joint is named after the
    keypoint it carries (e.g. ``index1`` for ``index.mcp``), the tips are fixed links (``index_tip``)."""
    check_side(side)
    base, steps = _chain(side)
    links = [Link("wrist", _PALM_MASS, (_palm(side),))]
    joints = []
    for f, finger in enumerate(jaas.FINGERS):
        parent, offset = "wrist", base[f]
        masses = _PHALANX_MASS.get(finger, _FINGER_PHALANX_MASS)
        radii = _PHALANX_RADIUS.get(finger, _FINGER_PHALANX_RADIUS)
        point_names = _finger_points(finger)
        for depth, joint_name in enumerate(jaas.JOINTS[f * _DEPTHS : (f + 1) * _DEPTHS]):
            prefix = joint_name.replace(".", "_")
            children = [f"{prefix}_x_link", f"{prefix}_y_link", point_names[depth]]
            for axis, child in zip("xyz", children, strict=True):
                unit = tuple(float(a == axis) for a in "xyz")
                xyz = tuple(map(float, offset)) if axis == "x" else (0.0, 0.0, 0.0)
                limits = dict(zip(("lower", "upper"), _joint_range(joint_name, "xyz".index(axis), side), strict=True))
                joints.append(Joint(f"{prefix}_{axis}", parent, child, xyz=xyz, axis=unit, **limits, **_JOINT_DYNAMICS))
                parent = child
            phalanx = Geom.segment("capsule", radii[depth], (0.0, 0.0, 0.0), steps[f, depth])
            links += [Link(children[0]), Link(children[1]), Link(children[2], masses[depth], (phalanx,))]
            offset = steps[f, depth]
        tip = point_names[-1]
        links.append(Link(tip))
        joints.append(Joint(f"{tip}_joint", parent, tip, type="fixed", xyz=tuple(map(float, offset))))
    return KinematicTree(f"canonical_hand_{side}", tuple(links), tuple(joints), exclude_contacts=_OVERLAPPING)


def _joint_range(joint: str, axis: int, side: str) -> tuple[float, float]:
    """JOINT_RANGES of one Euler axis of a JAAS joint, mirrored for the left hand."""
    lower, upper = JOINT_RANGES[joint][axis]
    return (-upper, -lower) if side == "left" and axis > 0 else (lower, upper)


def canonical_hand_urdf(side: str = "right") -> str:
    """The canonical hand of one side as a URDF string (see canonical_hand_description)."""
    return canonical_hand_description(side).to_urdf()
