"""Independent MANO joint chains for the tests: keypoints straight from MANO parameters (matrices, MANO's joint
order), written without the toolkit's kinematics, so a test can check a whole conversion + FK against them."""

from __future__ import annotations

import numpy as np

from advdex_common.skeleton import mano_template

MIRROR = np.array([-1.0, 1.0, 1.0])


def chain_keypoints(wrist_rotation: np.ndarray, local: np.ndarray, wrist: np.ndarray, side: str) -> np.ndarray:
    """(T, 21, 3) keypoints of MANO's mean-shape skeleton of ``side``: wrist rotation (T, 3, 3), the 15 joint
    rotations (T, 15, 3, 3) in MANO order, wrist joint position (T, 3)."""
    template = mano_template()
    joints, tips = template.joints(side), template.tip_points(side)
    parents = template.parents16
    rotations, positions = [wrist_rotation], [wrist]
    for j in range(1, 16):
        p = parents[j]
        positions.append(positions[p] + np.einsum("tij,j->ti", rotations[p], joints[j] - joints[p]))
        rotations.append(rotations[p] @ local[:, j - 1])
    for i, p in enumerate(template.tips_parent):
        positions.append(positions[p] + np.einsum("tij,j->ti", rotations[p], tips[i] - joints[p]))
    return np.stack(positions, 1)[:, list(template.keypoints21)]


def vitra_keypoints(wrist_rotation: np.ndarray, local: np.ndarray, wrist: np.ndarray, side: str) -> np.ndarray:
    """VITRA's recipe: pose the right-hand model (``local`` in the right model's terms) about its wrist joint,
    mirror it (x negated) for a left hand, then rotate by the world wrist rotation and move to ``wrist``."""
    frames = len(local)
    posed = chain_keypoints(np.broadcast_to(np.eye(3), (frames, 3, 3)), local, np.zeros((frames, 3)), "right")
    posed = posed * MIRROR if side == "left" else posed
    return np.einsum("tij,tkj->tki", wrist_rotation, posed) + wrist[:, None]
