"""A robot hand whose JAAS finger slots are the canonical hand's pose that puts its fingertips where the robot's
are (docs/embodiments.md, "One meaning of JAAS: the fingertip mapping"):

- to JAAS: robot joints -> the robot's fingertips (forward kinematics) -> the canonical hand's joints that reach
  them (the slot map's pose as the start);
- from JAAS: the canonical hand's fingertips -> the robot's joints that reach them, within their limits (the slot
  map's joints as the start), the wrist moved a little where the fingers alone cannot.

Both ways solve with dex-retargeting's position optimiser (``solver.PointSolver``), frame after frame, each frame
starting where the last one ended; fingertips are scaled about each finger's first joint by the ratio of the two
fingers' lengths. A target the robot cannot reach gives its nearest pose; the frames left farther than
REACH_TOLERANCE from a target are counted in the report (entry "unreachable", with the largest distance in
metres), never clipped silently.
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.description import Joint, KinematicTree, Link
from advdex_common.embodiments.base import ClipReport, Embodiment, native_to_pose, pose_to_native
from advdex_common.embodiments.mapped import MappedHand
from advdex_common.kinematics import KEYPOINT_NAMES, canonical_hand_description, hand_keypoints, mirror_hand
from advdex_retarget import REACH_TOLERANCE, UNREACHABLE
from advdex_retarget.solver import PointSolver

_WRIST_AT_ORIGIN = np.array([0.0, 0, 0, 1, 0, 0, 0, 1, 0])  # t = 0, R = I: keypoints in the canonical wrist frame


def _canonical_joint(slot: str) -> str:
    """A JAAS finger slot -> the canonical URDF's joint (``index.mcp.z`` -> ``index_mcp_z``)."""
    return slot.replace(".", "_")


# m, rad: how far the fingertip mapping may move the wrist from the command, for a frame the fingers cannot reach
WRIST_REACH, WRIST_TURN = 0.03, 0.3
FLOATING = ("wrist_x", "wrist_y", "wrist_z", "wrist_rx", "wrist_ry", "wrist_rz")


def with_floating_wrist(tree: KinematicTree) -> KinematicTree:
    """``tree`` under six joints that move its root (translation x, y, z, then rotation about x, y, z, in the
    root's frame), within WRIST_REACH and WRIST_TURN."""
    chain = ["retarget_base", *(f"{name}_link" for name in FLOATING[:-1]), tree.root]
    joints = tuple(
        Joint(
            name,
            chain[k],
            chain[k + 1],
            type="prismatic" if k < 3 else "revolute",
            axis=tuple(float(a == k % 3) for a in range(3)),
            lower=-(WRIST_REACH if k < 3 else WRIST_TURN),
            upper=WRIST_REACH if k < 3 else WRIST_TURN,
        )
        for k, name in enumerate(FLOATING)
    )
    links = tuple(Link(name) for name in chain[:-1])
    return dataclasses.replace(tree, links=links + tree.links, joints=joints + tree.joints)


def _finger_base(tree: KinematicTree, link: str) -> str:
    """The link that the first joint from the root toward ``link`` moves: its finger's base."""
    by_child = {j.child: j for j in tree.joints}
    while by_child[link].parent != tree.root:
        link = by_child[link].parent
    return link


class FingertipHand(Embodiment):
    """``slots`` (the hand's mapping file) with its fingers mapped through keypoints: ``pairs`` is a tuple of
    (canonical keypoint, robot link) whose positions are matched, ``tree`` the robot's kinematic tree (its right
    hand; the left is its mirror image and takes the same joint values).

    A robot point is its finger's base plus ``scale`` times the canonical point from the canonical finger's base
    (the bases are each finger's first joint; ``scale`` the ratio of the two fingers' rest lengths, base to tip),
    so that a stretched finger maps to a stretched finger and the round trip closes. A frame whose targets the
    fingers cannot reach from the commanded wrist is solved again with the wrist free to move by WRIST_REACH
    and WRIST_TURN (dex-retargeting's free-floating hand), from the commanded wrist."""

    def __init__(self, slots: MappedHand, tree: KinematicTree, pairs: tuple[tuple[str, str], ...]):
        self.slots = slots
        self.name, self.native_names, self.joint_names = slots.name, slots.native_names, slots.joint_names
        self.lower, self.upper = slots.lower, slots.upper  # the same joints, the same limits
        self.pairs = pairs
        self.rotation, self.xyz = slots.wrist_in_canonical["right"]  # the robot's root frame in the canonical one
        fingers = [f for f in jaas.FINGERS if any(h.startswith(f) for h, _ in pairs)]
        self.finger_slots = np.array([i for i, s in enumerate(jaas.HAND_SLOT_NAMES) if s.split(".")[0] in fingers])
        self.mask = np.zeros(jaas.HAND_DIM, bool)
        self.mask[jaas.WRIST] = True
        self.mask[self.finger_slots] = True
        self.keypoints = np.array([KEYPOINT_NAMES.index(h) for h, _ in pairs])
        human_joints = tuple(_canonical_joint(jaas.HAND_SLOT_NAMES[i]) for i in self.finger_slots)
        self.human = PointSolver(canonical_hand_description("right"), tuple(h for h, _ in pairs), human_joints)
        links = tuple(r for _, r in pairs)
        self.robot = PointSolver(tree, links)
        self.floating = PointSolver(with_floating_wrist(tree), links)
        if self.robot.joint_names != self.joint_names:
            raise ValueError(f"{self.name}: the tree's actuated joints {self.robot.joint_names} are not the mapping's")
        # per pair: its finger's base in both hands (the robot's root frame) and the scale between the fingers
        rest = hand_keypoints(np.concatenate([_WRIST_AT_ORIGIN, np.zeros(45)]))
        robot_rest = self.robot.points(np.zeros(len(self.joint_names)))
        bases = [_finger_base(tree, link) for link in links]
        self.robot_base = PointSolver(tree, tuple(bases)).points(np.zeros(len(self.joint_names)))
        human_bases = [KEYPOINT_NAMES.index(h.rstrip("0123456789").removesuffix("_tip") + "1") for h, _ in pairs]
        self.human_base = self._in_robot(rest[human_bases])
        human_length = np.linalg.norm(self._in_robot(rest[self.keypoints]) - self.human_base, axis=1)
        self.scale = (np.linalg.norm(robot_rest - self.robot_base, axis=1) / human_length)[:, None]
        self.lock = threading.Lock()  # the solvers keep pinocchio's state: one conversion at a time

    def _in_robot(self, points: np.ndarray) -> np.ndarray:
        """Points in the canonical wrist frame -> the robot's root frame."""
        return (points - self.xyz) @ self.rotation

    def _in_canonical(self, points: np.ndarray) -> np.ndarray:
        return points @ self.rotation.T + self.xyz

    @property
    def report_names(self) -> tuple[str, ...]:
        return (UNREACHABLE,)

    def hand_mask(self, side: str) -> np.ndarray:
        return self.mask.copy()

    def hand_to_jaas(self, native: np.ndarray, side: str) -> np.ndarray:
        out = self.slots.hand_to_jaas(native, side)  # the wrist, and the slot map's fingers to start from
        flat = np.asarray(native, np.float64).reshape(-1, self.native_dim)
        if not len(flat):
            return np.where(self.mask, out, 0.0)
        right = out.reshape(-1, jaas.HAND_DIM) if side == "right" else mirror_hand(out.reshape(-1, jaas.HAND_DIM))
        right = np.where(self.mask, right, 0.0)
        with self.lock:
            points = np.stack([self.robot.points(q) for q in flat[:, 6:]])
            targets = self._in_canonical(self.human_base + (points - self.robot_base) / self.scale)
            right[:, self.finger_slots], _, _ = self.human.solve(targets, right[0, self.finger_slots])
        hand = right if side == "right" else mirror_hand(right)
        hand[:, jaas.WRIST] = out.reshape(-1, jaas.HAND_DIM)[:, jaas.WRIST]
        return hand.reshape(out.shape)

    def hand_from_jaas(self, hand: np.ndarray, side: str) -> tuple[np.ndarray, ClipReport]:
        native, _ = self.slots.hand_from_jaas(hand, side)  # the wrist, and the slot map's joints to start from
        flat = native.reshape(-1, self.native_dim)
        if not len(flat):
            return native, ClipReport.none(self.report_names)
        right = np.asarray(hand, np.float64).reshape(-1, jaas.HAND_DIM)
        right = (right if side == "right" else mirror_hand(right)).copy()
        right[:, jaas.WRIST] = _WRIST_AT_ORIGIN
        points = self._in_robot(hand_keypoints(right)[:, self.keypoints])
        targets = self.robot_base + self.scale * (points - self.human_base)
        with self.lock:
            flat[:, 6:], distances, _ = self.robot.solve(targets, flat[0, 6:])
            for k in np.flatnonzero(distances.max(axis=1) > REACH_TOLERANCE):
                flat[k], distances[k] = self._moving_the_wrist(flat[k], targets[k])
        worst = distances.max(axis=1)
        report = ClipReport(
            (UNREACHABLE,), np.array([(worst > REACH_TOLERANCE).sum()]), np.array([worst.max(initial=0.0)])
        )
        return flat.reshape(native.shape), report

    def _moving_the_wrist(self, native: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One frame solved with the wrist free to move (from the commanded wrist and the fixed-wrist joints):
        its native vector and the keypoints' distances from their targets."""
        q, distances, _ = self.floating.solve(targets[None], np.r_[np.zeros(6), native[6:]])
        rotation, position = native_to_pose(native[:6])
        offset = Rotation.from_euler("XYZ", q[0, 3:6]).as_matrix()  # the chain's x, y, z turns, intrinsic
        wrist = pose_to_native(rotation @ offset, position + rotation @ q[0, :3])
        return np.concatenate([wrist, q[0, 6:]]), distances[0]
