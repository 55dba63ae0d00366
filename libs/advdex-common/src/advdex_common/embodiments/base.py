"""The embodiment interface: a native vector per hand <-> its JAAS slots, with a mask and a clipping report."""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from advdex_common import jaas
from advdex_common.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    matrix_to_r6d,
    r6d_to_matrix,
)


@dataclass(frozen=True)
class ClipReport:
    """How often ``from_jaas`` had to clip each native joint to its limits, and by how much at most."""

    joints: tuple[str, ...]
    n_clipped: np.ndarray  # (J,) int: frames clipped per joint
    max_excess: np.ndarray  # (J,) float: largest distance beyond the limit, native units

    @property
    def total(self) -> int:
        return int(self.n_clipped.sum())

    def merged(self, other: ClipReport) -> ClipReport:
        return ClipReport(self.joints, self.n_clipped + other.n_clipped, np.maximum(self.max_excess, other.max_excess))

    def summary(self) -> dict[str, dict[str, float]]:
        """Only the joints that were clipped: ``{joint: {"frames": n, "max_excess": x}}``."""
        return {
            j: {"frames": int(n), "max_excess": float(x)}
            for j, n, x in zip(self.joints, self.n_clipped, self.max_excess, strict=True)
            if n
        }

    @staticmethod
    def none(joints: tuple[str, ...] = ()) -> ClipReport:
        return ClipReport(joints, np.zeros(len(joints), np.int64), np.zeros(len(joints)))


def wrist_to_jaas(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation and (..., 3) position -> the 9 wrist slots (t, r6d)."""
    return np.concatenate([position, matrix_to_r6d(rotation)], axis=-1)


def jaas_to_wrist(hand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 9 wrist slots of (..., 54) hands -> (rotation (..., 3, 3), position (..., 3))."""
    return r6d_to_matrix(hand[..., jaas.WRIST_R6D]), hand[..., jaas.WRIST_T]


def pose_to_native(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """A wrist pose as the native layout's 6 numbers: position (3) + axis-angle (3)."""
    return np.concatenate([position, matrix_to_axis_angle(rotation)], axis=-1)


def native_to_pose(native: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The native layout's first 6 numbers -> (rotation (..., 3, 3), position (..., 3))."""
    return axis_angle_to_matrix(native[..., 3:6]), native[..., 0:3]


class Embodiment(ABC):
    """An embodiment maps its native vector (per hand or arm) to and from JAAS.

    ``to_jaas`` / ``from_jaas`` work on both hands: the native layout of a pair is [right native, left native],
    and an absent hand has zeros there and no active slots in the mask. Values of masked slots are ignored on the
    way back (taken as 0, the rest pose)."""

    name: str
    native_names: tuple[str, ...]  # one hand's native layout
    joint_names: tuple[str, ...] = ()  # the native entries that have joint limits

    @property
    def native_dim(self) -> int:
        return len(self.native_names)

    @property
    def report_names(self) -> tuple[str, ...]:
        """The entries of ``from_jaas``'s report: the joints it clips, unless the embodiment reports otherwise."""
        return self.joint_names

    @abstractmethod
    def hand_mask(self, side: str) -> np.ndarray:
        """(54,) bool: the slots this embodiment fills for one hand."""

    @abstractmethod
    def hand_to_jaas(self, native: np.ndarray, side: str) -> np.ndarray:
        """(..., D) native -> (..., 54) JAAS hand (masked slots are 0)."""

    @abstractmethod
    def hand_from_jaas(self, hand: np.ndarray, side: str) -> tuple[np.ndarray, ClipReport]:
        """(..., 54) JAAS hand (masked slots already 0) -> (..., D) native, clipped to the joint limits."""

    def to_jaas(self, native: np.ndarray, hands: tuple[str, ...] = jaas.HANDS) -> tuple[np.ndarray, np.ndarray]:
        """(..., 2D) native pair -> ((..., 108) float32 JAAS, (108,) mask) for the hands present."""
        native = np.asarray(native, np.float64)
        if native.shape[-1] != 2 * self.native_dim:
            raise ValueError(f"{self.name}: expected native pairs of width {2 * self.native_dim}, got {native.shape}")
        out = np.zeros((*native.shape[:-1], jaas.JAAS_DIM), np.float32)
        mask = np.zeros(jaas.JAAS_DIM, bool)
        flat_native, flat_out = native.reshape(-1, native.shape[-1]), out.reshape(-1, jaas.JAAS_DIM)
        for k, side in enumerate(jaas.HANDS):
            if side not in hands:
                continue
            mask[jaas.hand_slice(side)] = self.hand_mask(side)
            columns = slice(k * self.native_dim, (k + 1) * self.native_dim)

            def convert(rows: slice, columns=columns, side=side) -> None:
                flat_out[rows, jaas.hand_slice(side)] = self.hand_to_jaas(flat_native[rows, columns], side)

            _in_parallel(convert, len(flat_native))
        return out, mask

    def from_jaas(self, vector: np.ndarray, mask: np.ndarray | None = None) -> tuple[np.ndarray, ClipReport]:
        """(..., 108) JAAS (+ its (108,) or (..., 108) mask) -> ((..., 2D) native pair, clipping report).

        A hand with no active slot in ``mask`` comes back as zeros."""
        vector = np.asarray(vector, np.float64)
        if mask is not None:
            mask = np.broadcast_to(np.asarray(mask, bool), vector.shape)
            vector = np.where(mask, vector, 0.0)
        native = np.zeros((*vector.shape[:-1], 2 * self.native_dim))
        report = ClipReport.none(self.report_names)
        for k, side in enumerate(jaas.HANDS):
            if mask is not None and not mask[..., jaas.hand_slice(side)].any():
                continue
            hand = vector[..., jaas.hand_slice(side)]
            if mask is not None:  # a masked wrist is the identity pose, not r6d zeros
                hand = np.where(mask[..., jaas.hand_slice(side)], hand, _REST_HAND)
            part, clipped = self.hand_from_jaas(hand, side)
            native[..., k * self.native_dim : (k + 1) * self.native_dim] = part
            report = report.merged(clipped)
        return native.astype(np.float32), report


_BLOCK_FRAMES = 16384  # frames converted at a time: temporaries stay in cache instead of in fresh memory


def _in_parallel(convert, n: int) -> None:
    """``convert(rows)`` over blocks of frames, on one thread per core (the rotation kernels release the GIL)."""
    blocks = [slice(start, min(start + _BLOCK_FRAMES, n)) for start in range(0, n, _BLOCK_FRAMES)]
    if len(blocks) < 2:
        for rows in blocks:
            convert(rows)
        return
    with ThreadPoolExecutor(max_workers=min(len(blocks), os.cpu_count() or 1)) as pool:
        list(pool.map(convert, blocks))


def _rest_hand() -> np.ndarray:
    hand = np.zeros(jaas.HAND_DIM)
    hand[jaas.WRIST_R6D] = [1, 0, 0, 0, 1, 0]
    return hand


_REST_HAND = _rest_hand()
