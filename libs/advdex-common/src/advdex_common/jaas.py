"""JAAS v1, the Joint-Aligned Action Space: layout, slot names, index and mask helpers.

One hand is 54 numbers; a JAAS vector holds both hands, right = [0:54], left = [54:108]:

====== =================== ==========================================================================
offset slots               meaning
====== =================== ==========================================================================
0:3    ``wrist.t.{x,y,z}`` wrist joint (MANO J0) position, metres, in the store's reference frame
3:9    ``wrist.r6d.{0..5}`` wrist rotation R as its first two columns, column by column (R00 R10 R20 R01 R11 R21)
9:54   15 joints x xyz     finger joint rotation relative to its parent, intrinsic XYZ Euler, radians
====== =================== ==========================================================================

Every vector travels with a boolean mask of the same shape: True = the embodiment observes / controls it.
"""

from __future__ import annotations

import numpy as np

JAAS_VERSION = 1
HAND_DIM = 54
JAAS_DIM = 2 * HAND_DIM
HANDS = ("right", "left")
FINGERS = ("thumb", "index", "middle", "ring", "pinky")
JOINTS = (
    "thumb.cmc",
    "thumb.mcp",
    "thumb.ip",
    "index.mcp",
    "index.pip",
    "index.dip",
    "middle.mcp",
    "middle.pip",
    "middle.dip",
    "ring.mcp",
    "ring.pip",
    "ring.dip",
    "pinky.mcp",
    "pinky.pip",
    "pinky.dip",
)
WRIST_T = slice(0, 3)
WRIST_R6D = slice(3, 9)
WRIST = slice(0, 9)
FINGER_JOINTS = slice(9, 54)


def _hand_slot_names() -> tuple[str, ...]:
    names = [f"wrist.t.{a}" for a in "xyz"] + [f"wrist.r6d.{i}" for i in range(6)]
    names += [f"{joint}.{axis}" for joint in JOINTS for axis in "xyz"]
    return tuple(names)


HAND_SLOT_NAMES = _hand_slot_names()
SLOT_NAMES = tuple(f"{hand}.{name}" for hand in HANDS for name in HAND_SLOT_NAMES)
_INDEX = {name: i for i, name in enumerate(SLOT_NAMES)}


def _group_slice(prefix: str, names: tuple[str, ...]) -> slice | None:
    hits = [i for i, n in enumerate(names) if n == prefix or n.startswith(prefix + ".")]
    if not hits or hits != list(range(hits[0], hits[-1] + 1)):
        return None
    return slice(hits[0], hits[-1] + 1)


def slice_of(name: str) -> slice:
    """Slice of a slot or slot group in the 108-vector: ``slice_of("right.index")``, ``"left.wrist.t"``,
    ``"right.thumb.cmc.x"``, ``"left"``."""
    found = _group_slice(name, SLOT_NAMES)
    if found is None:
        raise KeyError(
            f"unknown JAAS slot or group {name!r} (e.g. 'right.index', 'left.wrist.r6d', 'right.index.pip.z')"
        )
    return found


def index_of(name: str) -> int:
    """Index of one slot, e.g. ``index_of("right.index.pip.z") == 23``."""
    try:
        return _INDEX[name]
    except KeyError:
        raise KeyError(f"unknown JAAS slot {name!r}; slot names look like 'right.index.pip.z'") from None


def hand_slice(hand: str) -> slice:
    """``slice(0, 54)`` for ``"right"``, ``slice(54, 108)`` for ``"left"``."""
    if hand not in HANDS:
        raise KeyError(f"unknown hand {hand!r}; expected one of {HANDS}")
    start = HANDS.index(hand) * HAND_DIM
    return slice(start, start + HAND_DIM)


def joint_index(joint: str) -> int:
    """Position of a finger joint (``"index.pip"``) in the 15-joint order."""
    return JOINTS.index(joint)


def empty(shape: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """A zero JAAS array of ``shape + (108,)`` with an all-False mask."""
    return np.zeros((*shape, JAAS_DIM), np.float32), np.zeros((*shape, JAAS_DIM), bool)


def mask_of(*names: str) -> np.ndarray:
    """A (108,) mask with the given slots or groups set, e.g. ``mask_of("right.wrist", "right.index")``."""
    mask = np.zeros(JAAS_DIM, bool)
    for name in names:
        mask[slice_of(name)] = True
    return mask


def hands_present(mask: np.ndarray) -> dict[str, np.ndarray]:
    """Per hand, whether any of its slots is active (over the trailing axis)."""
    mask = np.asarray(mask, bool)
    return {hand: mask[..., hand_slice(hand)].any(-1) for hand in HANDS}
