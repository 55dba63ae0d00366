"""The kinematic tree of each embodiment and side, the one source of its MuJoCo model.

The human hand is advdex-common's canonical hand (its left side is already the mirror image, x -> -x). A robot's
left hand or arm is its right description mirrored through the native y axis (docs/jaas.md, "Left hands"), so
that it takes the same native joint values; its wrist frame is mirrored as MappedHand.wrist_in_canonical does.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from advdex_common.description import Geom, Joint, KinematicTree, load_hand_description
from advdex_common.embodiments.mapped import MIRROR, NATIVE_MIRROR
from advdex_common.errors import InputError
from advdex_common.kinematics import canonical_hand_description
from advdex_common.skeleton import check_side

EMBODIMENTS = ("mano", "dexh13", "gripper")


@functools.cache
def hand_description(embodiment: str, side: str = "right") -> KinematicTree:
    """The kinematic tree of ``embodiment`` ("mano" = the canonical human hand, "dexh13", "gripper"); cached, the
    tree being immutable."""
    check_side(side)
    if embodiment == "mano":
        return canonical_hand_description(side)
    if embodiment not in EMBODIMENTS:
        raise InputError(f"unknown embodiment {embodiment!r} for simulation; expected one of {EMBODIMENTS}")
    tree = load_hand_description(embodiment)
    return tree if side == "right" else mirror_tree(tree)


def _times(matrix: np.ndarray, vector) -> tuple[float, float, float]:
    return tuple(float(a) for a in matrix @ np.asarray(vector, float))


def _mirror_rpy(rpy) -> tuple[float, float, float]:
    """The rpy of N R N, N = NATIVE_MIRROR = diag(1, -1, 1): N Rz(c) Ry(b) Rx(a) N = Rz(-c) Ry(b) Rx(-a)."""
    roll, pitch, yaw = rpy
    return (-roll + 0.0, pitch + 0.0, -yaw + 0.0)


def _mirror_joint(joint: Joint) -> Joint:
    # N Rot(a, q) N = Rot(-N a, q) for a reflection N: a hinge keeps its angle about the negated mirrored axis;
    # a slide keeps its displacement along the mirrored axis.
    axis = _times(-NATIVE_MIRROR if joint.type == "revolute" else NATIVE_MIRROR, joint.axis)
    return dataclasses.replace(joint, xyz=_times(NATIVE_MIRROR, joint.xyz), rpy=_mirror_rpy(joint.rpy), axis=axis)


def _mirror_geom(geom: Geom) -> Geom:
    # primitives are symmetric about their local planes: a mirrored shape is the same shape at the mirrored pose
    return dataclasses.replace(geom, xyz=_times(NATIVE_MIRROR, geom.xyz), rpy=_mirror_rpy(geom.rpy))


def mirror_tree(tree: KinematicTree) -> KinematicTree:
    """The mirror image of a right-hand tree through its native y axis: the left hand of the same robot."""
    rotation = MIRROR @ np.asarray(tree.root_rotation) @ NATIVE_MIRROR
    return dataclasses.replace(
        tree,
        name=f"{tree.name}_left",
        links=tuple(dataclasses.replace(link, geoms=tuple(map(_mirror_geom, link.geoms))) for link in tree.links),
        joints=tuple(map(_mirror_joint, tree.joints)),
        root_xyz=_times(MIRROR, tree.root_xyz),
        root_rotation=tuple(tuple(float(a) for a in row) for row in rotation),
    )
