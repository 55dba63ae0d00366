"""The hold-still baseline: the hand kept at the state the chunk was predicted from, over the whole chunk.

A model that does not beat it has learned nothing about motion; ``evaluate_keypoints`` scores it through the same
functions as the model's prediction and reports the ratio model / baseline.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hand_metrics.inputs import HandKeypoints

NAME = "hold_still"


def _repeat_over_chunk(state: np.ndarray, chunk_shape: tuple[int, ...]) -> np.ndarray:
    """(M, ...) -> (M, H, ...) without copying."""
    return np.broadcast_to(state[:, None], chunk_shape)


def why_no_hold_still(data: HandKeypoints, invalid: np.ndarray) -> str | None:
    """Why the state cannot give the baseline, or None when it can: it must hold every keypoint (and active
    finger-joint angle) that some frame of its chunk counts, in every sample the model's metrics count. A
    partial baseline would be scored on other samples than the model, so there is none."""
    if data.state is None:
        return "no state in the input (a keypoint file without state_keypoints)"
    missing = (~np.isfinite(data.state).all(-1) & data.valid.any(1)).any((1, 2))
    if data.angles is not None:
        missing |= (~np.isfinite(data.angles.state) & data.angles.active.any(1)).any((1, 2))
    missing &= ~invalid
    if missing.any():
        return (
            f"the state lacks a hand that its chunk observes in {int(missing.sum())} of {len(missing)} sample(s) "
            "(NaN / Inf, or the hand masked in the state)"
        )
    return None


def hold_still(data: HandKeypoints) -> HandKeypoints:
    """``data`` with the prediction replaced by the state repeated over the chunk (masked as the model's)."""
    angles = data.angles
    if angles is not None:
        angles = replace(angles, pred=_repeat_over_chunk(angles.state, angles.pred.shape))
    return replace(data, pred=_repeat_over_chunk(data.state, data.pred.shape), angles=angles)
