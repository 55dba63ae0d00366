"""Hand motion in JAAS: a hand pose (canonical wrist rotation and position in the world, 45 finger slots) and
minimum-jerk interpolation between poses, one JAAS row per control step."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from advdex_common import jaas
from advdex_common.embodiments.base import wrist_to_jaas


@dataclass(frozen=True)
class HandPose:
    """The canonical wrist's world rotation (3, 3) and position (3,), the 45 JAAS finger slots, and the grip's
    aperture when the fingers are one of its postures."""

    rotation: np.ndarray
    position: np.ndarray
    fingers: np.ndarray
    aperture: float | None = None

    def row(self) -> np.ndarray:
        """The right hand's 54 JAAS slots."""
        hand = np.empty(jaas.HAND_DIM)
        hand[jaas.WRIST] = wrist_to_jaas(self.rotation, self.position)
        hand[jaas.FINGER_JOINTS] = self.fingers
        return hand

    def but(self, **changes) -> HandPose:
        return replace(self, **changes)


def min_jerk(n: int) -> np.ndarray:
    """(n,) phases in (0, 1] of a minimum-jerk profile sampled at the ends of n equal steps."""
    s = np.arange(1, n + 1) / n
    return s**3 * (10 - 15 * s + 6 * s**2)


def interpolate(start: HandPose, end: HandPose, steps: int) -> np.ndarray:
    """(steps, 54) rows from just after ``start`` to ``end``: position and fingers blended, rotation slerped,
    along one minimum-jerk profile."""
    steps = max(int(steps), 1)
    s = min_jerk(steps)
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start.rotation, end.rotation])))
    rows = np.empty((steps, jaas.HAND_DIM))
    rows[:, jaas.WRIST_T] = start.position + s[:, None] * (end.position - start.position)
    rows[:, jaas.WRIST_R6D] = wrist_to_jaas(slerp(s).as_matrix(), np.zeros((steps, 3)))[:, 3:]
    rows[:, jaas.FINGER_JOINTS] = start.fingers + s[:, None] * (end.fingers - start.fingers)
    return rows
