"""``jaas-map keypoints``: the 21 keypoints of each hand in every frame of a store, by the canonical hand's
forward kinematics (advdex_common.kinematics), for plots and for checks against an estimator's own joints."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from advdex_common import jaas
from advdex_common.files import write_npz
from advdex_common.kinematics import KEYPOINT_NAMES, jaas_keypoints, keypoint_mask
from advdex_common.store import JaasStore

_BLOCK_FRAMES = 65536  # frames through the FK at a time: bounded memory on long stores


def store_keypoints(store: JaasStore) -> tuple[np.ndarray, np.ndarray]:
    """((N, 2, 21, 3) float32 keypoints in metres, [right, left], OpenPose order, NaN where not observed;
    (N, 2, 21) bool: observed). A keypoint is observed when its hand's wrist and every joint on its chain are."""
    vectors, masks = store.load("jaas"), store.load("jaas_mask")
    points = np.empty((len(vectors), len(jaas.HANDS), len(KEYPOINT_NAMES), 3), np.float32)
    valid = np.asarray(keypoint_mask(masks), bool)
    for start in range(0, len(vectors), _BLOCK_FRAMES):
        rows = slice(start, start + _BLOCK_FRAMES)
        points[rows] = jaas_keypoints(vectors[rows].astype(np.float64))
    points[~valid] = np.nan
    return points, valid


def write_keypoints(store: JaasStore, out: str, overwrite: bool = False) -> str:
    """Write ``out`` (.npz): keypoints, valid, episode_ends, keypoint_names, hands; returns its path."""
    points, valid = store_keypoints(store)
    arrays = {
        "keypoints": points,
        "valid": valid,
        "episode_ends": store.episode_ends,
        "keypoint_names": np.array(KEYPOINT_NAMES),
        "hands": np.array(jaas.HANDS),
    }
    write_npz(Path(out), arrays, overwrite, compressed=True)
    return out
