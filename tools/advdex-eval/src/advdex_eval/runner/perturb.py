"""Perturbed execution of demonstrations (DART: Laskey et al. 2017, "DART: Noise Injection for Robust Imitation
Learning"): the hand executes the supervisor's command plus a slowly varying offset, while the demonstration
records the supervisor's own command. A policy cloned from such demos has seen states off the supervisor's path
and the command that leads back from each, which a clean demonstration never shows (docs/advdex-eval.md,
"Perturbed demonstrations")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_common.rotations import axis_angle_to_matrix, matrix_to_r6d, r6d_to_matrix


@dataclass(frozen=True)
class Perturbation:
    """Standard deviations of the offset at ``scale`` 1 (each an AR(1) process over control steps, correlation
    ``correlation`` per step: about 1 s at 10 Hz, so the hand drifts off the path rather than jitters)."""

    scale: float = 0.0  # 0: clean execution
    wrist_m: float = 0.01  # wrist translation, metres per axis
    wrist_rad: float = 0.05  # wrist rotation, radians per axis (a rotation vector composed on the left)
    finger_rad: float = 0.05  # every finger joint slot
    correlation: float = 0.9

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale) and self.scale >= 0):
            raise InputError(f"--perturb must be a finite number >= 0, got {self.scale!r}")
        if not 0 <= self.correlation < 1:
            raise InputError(f"the perturbation's correlation must be in [0, 1), got {self.correlation!r}")


class Perturber:
    """The offsets of one episode, drawn from ``seed``; ``__call__`` turns the rows about to be executed (JAAS,
    in order of execution) into the perturbed ones, inactive slots untouched."""

    def __init__(self, settings: Perturbation, seed: int):
        self.settings, self.rng = settings, np.random.default_rng(seed)
        self.sigma = settings.scale * np.array(
            [settings.wrist_m] * 3 + [settings.wrist_rad] * 3 + [settings.finger_rad] * 45
        )
        self.offset = self.sigma * self.rng.standard_normal(len(self.sigma))  # stationary from the first step

    def step(self) -> np.ndarray:
        rho = self.settings.correlation
        noise = self.sigma * self.rng.standard_normal(len(self.sigma))
        self.offset = rho * self.offset + np.sqrt(1 - rho**2) * noise
        return self.offset

    def __call__(self, rows: np.ndarray, mask: np.ndarray) -> np.ndarray:
        out = np.array(rows, np.float64)
        for row, active in zip(out, np.broadcast_to(mask, out.shape), strict=True):
            offset = self.step()
            for side in jaas.HANDS:
                hand = row[jaas.hand_slice(side)]  # a view: edits land in ``out``
                on = active[jaas.hand_slice(side)]
                if on[jaas.WRIST_T].all():
                    hand[jaas.WRIST_T] += offset[:3]
                if on[jaas.WRIST_R6D].all():
                    turn = axis_angle_to_matrix(offset[3:6])
                    hand[jaas.WRIST_R6D] = matrix_to_r6d(turn @ r6d_to_matrix(hand[jaas.WRIST_R6D]))
                fingers = on[jaas.FINGER_JOINTS]
                hand[jaas.FINGER_JOINTS][fingers] += offset[6:][fingers]
        return out
