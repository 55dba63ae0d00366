"""hand-metrics: d_h-o, MPJPE, MWTE and PCK-AUC for predicted hand trajectories, beside the hold-still baseline.

``evaluate(source)`` is the API the other tools call; ``hand-metrics`` (``hand_metrics.cli``) is its CLI.
"""

from __future__ import annotations

import os

from advdex_common.predictions import PredictionStore
from hand_metrics.inputs import HandKeypoints, from_arrays, load
from hand_metrics.metrics import HEADLINE, evaluate_keypoints

__all__ = ["HEADLINE", "HandKeypoints", "evaluate", "from_arrays", "load"]


def evaluate(
    source: str | os.PathLike | PredictionStore | HandKeypoints,
    *,
    bootstrap: int = 1000,
    seed: int = 0,
    name: str | None = None,
) -> dict:
    """Every metric of one input (a prediction store path / URL / object, a keypoint file ``*.npz``, or
    ``from_arrays(...)``) as the JSON summary ``hand-metrics --json`` prints."""
    return evaluate_keypoints(load(source), bootstrap=bootstrap, seed=seed, name=name)
