"""Each embodiment's pinch grip, found from its own kinematics: finger postures (in JAAS) at which the thumb side
and the finger side of the hand face each other across a given aperture, with the grip's centre and axis in the
canonical wrist frame. The planner closes a grip by moving between these postures, whatever the hand is."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

from advdex_common import jaas
from advdex_common.embodiments.base import wrist_to_jaas
from advdex_common.kinematics import JOINT_RANGES
from advdex_eval.sim import HandModel, hand_spec

# The fingertip sites on each side of the pinch; the first group is the thumb's side.
OPPOSITION = {
    "dexh13": (("thumb_tip",), ("index_tip", "middle_tip")),
    "mano": (("thumb_tip",), ("index_tip", "middle_tip")),
    "gripper": (("finger_b_tip",), ("finger_a_tip",)),
}
APERTURES = np.linspace(0.0, 0.12, 13)  # metres between the two sides' tips, the grips solved for


@dataclass(frozen=True)
class Grip:
    """Postures of one embodiment's pinch: ``fingers[k]`` (45 JAAS finger slots) opens the tips ``apertures[k]``
    apart (the aperture the hand reaches: a gripper stops at its stroke) with the grip's ``centre`` and unit
    ``axis`` (thumb side -> finger side) fixed in the canonical wrist frame; ``approach`` is the unit direction
    from the centre away from the wrist, perpendicular to the axis (a grip is lowered onto an object along it)."""

    embodiment: str
    apertures: np.ndarray
    fingers: np.ndarray
    centre: np.ndarray
    axis: np.ndarray
    approach: np.ndarray
    open_fingers: np.ndarray  # the JAAS rest (flat hand, open jaw)

    def posture(self, aperture: float) -> np.ndarray:
        """The 45 finger slots opening the grip ``aperture`` metres (interpolated; clamped to the solved range)."""
        return np.array([np.interp(aperture, self.apertures, self.fingers[:, k]) for k in range(45)])

    @property
    def max_aperture(self) -> float:
        return float(self.apertures[-1])

    def frame(self) -> np.ndarray:
        """(3, 3) grip frame in the canonical wrist frame: columns axis, approach x axis, approach."""
        return np.stack([self.axis, np.cross(self.approach, self.axis), self.approach], axis=1)


# The pinch synergy: the JAAS slots the grip moves. The four fingers flex together (one value per joint level,
# the distal joint with the middle one); the thumb's nine slots are free.
FINGER_LEVELS = (("mcp.z",), ("pip.z", "dip.z"))
THUMB_SLOTS = tuple(f"thumb.{joint}.{axis}" for joint in ("cmc", "mcp", "ip") for axis in "xyz")
THUMB_SEED = {"thumb.cmc.z": 0.5, "thumb.mcp.y": -0.5, "thumb.mcp.z": 0.2, "thumb.ip.y": -0.3, "thumb.ip.z": 0.2}


def _synergy() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(matrix (45, V) from the V synergy values to the finger slots, lower (V,), upper (V,), seed (V,))."""
    columns, lower, upper, seed = [], [], [], []
    for level in FINGER_LEVELS:
        column = np.zeros(45)
        for finger in jaas.FINGERS[1:]:
            for joint_axis in level:
                column[jaas.joint_index(f"{finger}.{joint_axis.split('.')[0]}") * 3 + "xyz".index(joint_axis[-1])] = 1
        columns.append(column)
        lo, hi = JOINT_RANGES[f"index.{level[0].split('.')[0]}"][2]
        lower.append(0.0), upper.append(hi), seed.append(0.3)
    for slot in THUMB_SLOTS:
        column = np.zeros(45)
        joint, axis = slot.rsplit(".", 1)
        column[jaas.joint_index(joint) * 3 + "xyz".index(axis)] = 1
        columns.append(column)
        lo, hi = JOINT_RANGES[joint]["xyz".index(axis)]
        lower.append(lo), upper.append(hi), seed.append(THUMB_SEED.get(slot, 0.0))
    return np.stack(columns, axis=1), np.array(lower), np.array(upper), np.array(seed)


class _Posable:
    """A bare hand with its canonical wrist frame at the world origin, posed from JAAS finger slots for forward
    kinematics (through the embodiment's own from_jaas, joint limits included)."""

    def __init__(self, embodiment: str):
        self.model = hand_spec(embodiment).compile()
        self.data = mujoco.MjData(self.model)
        self.hand = HandModel(self.model, embodiment)
        self.jaas = np.zeros(jaas.JAAS_DIM)
        self.jaas[jaas.WRIST] = wrist_to_jaas(np.eye(3), np.zeros(3))
        self.mask = jaas.mask_of("right")
        thumb, fingers = OPPOSITION[embodiment]
        site = functools.partial(mujoco.mj_name2id, self.model, mujoco.mjtObj.mjOBJ_SITE)
        self.sides = ([site(s) for s in thumb], [site(s) for s in fingers])

    def tips(self, fingers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The mean tip of the thumb's side and of the fingers' side for 45 JAAS finger slots."""
        self.jaas[jaas.FINGER_JOINTS] = fingers
        native, _ = self.hand.embodiment.from_jaas(self.jaas, self.mask)
        self.hand.set_native(self.data, native[: self.hand.embodiment.native_dim])
        mujoco.mj_kinematics(self.model, self.data)
        return tuple(self.data.site_xpos[ids].mean(axis=0) for ids in self.sides)


@functools.cache
def grip(embodiment: str) -> Grip:
    """The embodiment's pinch grip (solved once per process, deterministic)."""
    hand = _Posable(embodiment)
    matrix, lower, upper, seed = _synergy()

    def solve(width: float, start: np.ndarray, keep: tuple | None) -> np.ndarray:
        def residuals(v):
            t, f = hand.tips(matrix @ v)
            r = [[10 * (np.linalg.norm(t - f) - width)], 0.02 * (v - seed)]
            if keep is not None:
                centre, axis = keep
                d = f - t
                r += [10 * ((t + f) / 2 - centre), 0.5 * np.cross(d / max(np.linalg.norm(d), 1e-9), axis)]
            return np.concatenate(r)

        return least_squares(residuals, start, bounds=(lower, upper), diff_step=1e-3, method="dogbox").x

    widest = solve(APERTURES[-1], seed, None)
    t, f = hand.tips(matrix @ widest)
    centre, axis = (t + f) / 2, (f - t) / np.linalg.norm(f - t)
    postures, reached, v = [], [], widest
    for width in APERTURES[::-1]:
        v = solve(width, v, (centre, axis))
        t, f = hand.tips(matrix @ v)
        postures.append(matrix @ v)
        reached.append(np.linalg.norm(f - t))
    approach = centre - axis * (centre @ axis)
    return Grip(embodiment, np.array(reached[::-1]), np.array(postures[::-1]), centre, axis,
                approach / np.linalg.norm(approach), np.zeros(45))  # fmt: skip
