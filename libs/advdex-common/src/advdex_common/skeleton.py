"""The canonical hand's skeleton: the MANO mean-shape template (data/mano_mean_skeleton.json), in metres.

The file gives the right hand in MANO's model frame (wrist-to-middle-finger roughly -X, palm normal roughly -Y,
thumb side roughly +Z); the left template is its mirror image, x negated (MANO's left model).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from advdex_common.errors import InputError
from advdex_common.jaas import HANDS

MIRROR = np.diag([-1.0, 1.0, 1.0])  # right <-> left: x negated


def check_side(side: str) -> None:
    if side not in HANDS:
        raise InputError(f"unknown hand side {side!r}; expected one of {HANDS}")


def _mirrored(points: np.ndarray, side: str) -> np.ndarray:
    check_side(side)
    return points @ MIRROR if side == "left" else points.copy()


@dataclass(frozen=True)
class ManoTemplate:
    """The right-hand template at mean shape and flat pose (read-only arrays, metres, MANO model frame).

    ``keypoints21[k]`` indexes ``concat(joints16, tips)`` for keypoint k of the 21 (``keypoint_names``)."""

    joint_names16: tuple[str, ...]
    joints16: np.ndarray  # (16, 3), MANO16 order
    parents16: tuple[int, ...]  # -1 for the wrist
    tip_names: tuple[str, ...]  # thumb, index, middle, ring, pinky
    tips: np.ndarray  # (5, 3)
    tips_parent: tuple[int, ...]  # MANO16 index of each tip's last joint
    keypoint_names: tuple[str, ...]  # 21
    keypoints21: tuple[int, ...]

    def joints(self, side: str = "right") -> np.ndarray:
        """(16, 3) template joints of one side."""
        return _mirrored(self.joints16, side)

    def tip_points(self, side: str = "right") -> np.ndarray:
        """(5, 3) template fingertips of one side."""
        return _mirrored(self.tips, side)

    def template_keypoints(self, side: str = "right") -> np.ndarray:
        """(21, 3) keypoints of the flat hand, wrist at its template position J0."""
        return np.concatenate([self.joints(side), self.tip_points(side)])[list(self.keypoints21)]

    def j0(self, side: str = "right") -> np.ndarray:
        """(3,) the wrist joint J0 of the template."""
        return self.joints(side)[0]


def _frozen(values) -> np.ndarray:
    array = np.asarray(values, np.float64) / 1000.0
    array.flags.writeable = False
    return array


@functools.cache
def mano_template() -> ManoTemplate:
    """The template, loaded once from the package data."""
    text = resources.files("advdex_common").joinpath("data/mano_mean_skeleton.json").read_text()
    raw = json.loads(text)
    if raw["units"] != "mm":
        raise ValueError(f"mano_mean_skeleton.json: expected units 'mm', got {raw['units']!r}")
    index_list = raw["keypoints21_from_mano16_plus_tips"]
    keypoints21 = tuple(json.loads(index_list[index_list.index("[") :]))
    return ManoTemplate(
        joint_names16=tuple(raw["mano16_order"]),
        joints16=_frozen(raw["mano16_mm"]),
        parents16=tuple(raw["mano16_parents"]),
        tip_names=tuple(raw["tips_order"]),
        tips=_frozen(raw["tips_mm"]),
        tips_parent=tuple(raw["tips_parent_mano16"]),
        keypoint_names=tuple(name.strip() for name in raw["keypoints21_order"].split(",")),
        keypoints21=keypoints21,
    )


def template_keypoints(side: str = "right") -> np.ndarray:
    """(21, 3) flat-hand keypoints of the template of one side, metres, wrist at J0."""
    return mano_template().template_keypoints(side)


def j0(side: str = "right") -> np.ndarray:
    """(3,) the template's wrist joint J0 of one side, metres."""
    return mano_template().j0(side)
