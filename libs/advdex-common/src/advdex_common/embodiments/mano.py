"""MANO hands as a JAAS embodiment.

Native layout per hand (51): ``transl`` (3, metres), ``global_orient`` (3, axis-angle), ``hand_pose`` (45 =
15 joints x axis-angle, in MANO's joint order index1-3, middle1-3, pinky1-3, ring1-3, thumb1-3), relative to the
flat hand. The wrist joint's world position is ``transl + J0``, J0 being the template's wrist joint (mean shape,
or the subject's own when known), because MANO rotates the hand about J0.
"""

from __future__ import annotations

import numpy as np

from advdex_common import jaas
from advdex_common.embodiments.base import ClipReport, Embodiment, jaas_to_wrist, wrist_to_jaas
from advdex_common.rotations import (
    axis_angle_to_euler_xyz,
    axis_angle_to_matrix,
    euler_xyz_to_axis_angle,
    matrix_to_axis_angle,
)
from advdex_common.skeleton import j0 as template_j0

MANO_JOINTS = (
    "index1",
    "index2",
    "index3",
    "middle1",
    "middle2",
    "middle3",
    "pinky1",
    "pinky2",
    "pinky3",
    "ring1",
    "ring2",
    "ring3",
    "thumb1",
    "thumb2",
    "thumb3",
)
_MANO_OF_JAAS = {
    "thumb.cmc": "thumb1",
    "thumb.mcp": "thumb2",
    "thumb.ip": "thumb3",
    "index.mcp": "index1",
    "index.pip": "index2",
    "index.dip": "index3",
    "middle.mcp": "middle1",
    "middle.pip": "middle2",
    "middle.dip": "middle3",
    "ring.mcp": "ring1",
    "ring.pip": "ring2",
    "ring.dip": "ring3",
    "pinky.mcp": "pinky1",
    "pinky.pip": "pinky2",
    "pinky.dip": "pinky3",
}
# MANO_ORDER[k] = MANO joint index of JAAS joint k
MANO_ORDER = np.array([MANO_JOINTS.index(_MANO_OF_JAAS[j]) for j in jaas.JOINTS])
JAAS_ORDER = np.argsort(MANO_ORDER)  # JAAS joint index of MANO joint k


class Mano(Embodiment):
    """MANO parameters <-> JAAS: every slot of each present hand is filled."""

    name = "mano"
    native_names = (
        *(f"transl.{a}" for a in "xyz"),
        *(f"global_orient.{i}" for i in range(3)),
        *(f"hand_pose.{j}.{i}" for j in MANO_JOINTS for i in range(3)),
    )

    def __init__(self, j0: dict[str, np.ndarray] | None = None):
        """``j0``: the wrist joint (metres, model frame) per side; mean shape by default."""
        self.j0 = {side: np.asarray((j0 or {}).get(side, template_j0(side)), np.float64) for side in jaas.HANDS}

    def hand_mask(self, side: str) -> np.ndarray:
        return np.ones(jaas.HAND_DIM, bool)

    def hand_to_jaas(self, native: np.ndarray, side: str) -> np.ndarray:
        rotation = axis_angle_to_matrix(native[..., 3:6])
        wrist = wrist_to_jaas(rotation, native[..., 0:3] + self.j0[side])
        pose = native[..., 6:51].reshape(*native.shape[:-1], 15, 3)[..., MANO_ORDER, :]
        fingers = axis_angle_to_euler_xyz(pose).reshape(*native.shape[:-1], 45)
        return np.concatenate([wrist, fingers], axis=-1)

    def hand_from_jaas(self, hand: np.ndarray, side: str) -> tuple[np.ndarray, ClipReport]:
        rotation, position = jaas_to_wrist(hand)
        euler = hand[..., jaas.FINGER_JOINTS].reshape(*hand.shape[:-1], 15, 3)[..., JAAS_ORDER, :]
        pose = euler_xyz_to_axis_angle(euler).reshape(*hand.shape[:-1], 45)
        native = np.concatenate([position - self.j0[side], matrix_to_axis_angle(rotation), pose], axis=-1)
        return native, ClipReport.none()
