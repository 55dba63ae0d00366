"""Prediction stores for the hand-metrics tests: random, plausible JAAS chunks and the arrays of a store."""

import numpy as np

from advdex_common import jaas


def jaas_chunks(m=6, h=3, seed=0):
    """Random, plausible JAAS chunks of both hands: wrists near the origin, identity-ish orientation."""
    rng = np.random.default_rng(seed)
    x = np.zeros((m, h, 108), np.float32)
    for hand in jaas.HANDS:
        s = jaas.hand_slice(hand)
        x[..., s.start : s.start + 3] = rng.normal(scale=0.1, size=(m, h, 3))
        x[..., s.start + 3 : s.start + 9] = [1, 0, 0, 0, 1, 0] + rng.normal(scale=0.1, size=(m, h, 6))
        x[..., s.start + 9 : s.stop] = rng.normal(scale=0.3, size=(m, h, 45))
    return x


def store_arrays(m=6, h=3, **overrides):
    gt = jaas_chunks(m, h)
    arrays = dict(
        pred=gt + np.float32(0.01) * (np.arange(108) == 0),  # right wrist 10 mm along x
        gt=gt,
        mask=np.ones((m, h, 108), bool),
        state=gt[:, 0],
        sample_episode=np.arange(m),
        sample_frame=np.zeros(m, np.int64),
        source_store="demo.zarr",
        checkpoint="ckpt",
    )
    return arrays | overrides
