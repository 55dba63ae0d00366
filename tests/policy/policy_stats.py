"""Policy normalisation for tests that build models on synthetic masked stats."""

from __future__ import annotations

import numpy as np

from advdex_common.store import masked_stats


def synthetic_policy_stats(x: np.ndarray, mask: np.ndarray, seed: int = 0) -> dict:
    """masked_stats of (x, mask) with a ``relative`` section: the stats of random offsets (a tenth of x's spread)
    in the same slots, as a relative-chunk policy needs."""
    rng = np.random.default_rng(seed)
    offsets = (rng.normal(size=x.shape) * 0.1 * x.std()).astype(np.float32)
    return {**masked_stats(x, mask), "relative": masked_stats(offsets, mask)}
