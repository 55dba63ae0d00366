"""Per-dimension masked statistics of a (N, D) array: the ``stats`` attribute of a JAAS store."""

from __future__ import annotations

import numpy as np

from advdex_common.errors import InputError

STAT_KEYS = ("mean", "std", "min", "max", "q01", "q99", "count")
_TILE = 8192  # rows per step of the cache-friendly transpose


class MaskedStats:
    """Accumulates masked statistics over blocks of rows, so a writer can feed the rows it writes. Exact: it
    keeps each dimension's masked values (4 bytes each) until ``result``."""

    def __init__(self, dims: int):
        self.dims = dims
        self._values: list[list[np.ndarray]] = [[] for _ in range(dims)]
        self._columns = np.empty((dims, 0), np.float32)

    def update(self, x: np.ndarray, mask: np.ndarray) -> None:
        if x.ndim != 2 or x.shape[1] != self.dims or mask.shape != x.shape:
            raise InputError(f"masked_stats: x {x.shape} and mask {mask.shape} must both be (N, {self.dims})")
        if self._columns.shape[1] < len(x):
            self._columns = np.empty((self.dims, len(x)), np.float32)
        columns = self._columns[:, : len(x)]  # column-major copy: every per-dimension pass reads contiguous memory
        for start in range(0, len(x), _TILE):
            columns[:, start : start + _TILE] = x[start : start + _TILE].T
        count = mask.sum(axis=0)
        full = np.flatnonzero(count == len(x))
        kept = columns[full]  # one copy for all fully observed dimensions (the common case)
        for row, j in enumerate(full):
            self._values[j].append(kept[row])
        for j in np.flatnonzero((count > 0) & (count < len(x))):
            self._values[j].append(columns[j][mask[:, j]])

    def result(self) -> dict[str, list]:
        """Per dimension: mean, std (population), min, max, the 1% and 99% quantiles (numpy's default linear
        method) and count; None (JSON null) for every value of a dimension with count 0."""
        stats: dict[str, list] = {key: [None] * self.dims for key in STAT_KEYS}
        for j, parts in enumerate(self._values):
            v = np.concatenate(parts) if parts else np.empty(0, np.float32)
            stats["count"][j] = len(v)
            if len(v):
                mean = v.mean(dtype=np.float64)
                std = np.sqrt(np.mean(np.square(v - mean), dtype=np.float64))
                values = (mean, std, v.min(), v.max(), tail_quantile(v, 0.01), tail_quantile(v, 0.99))
                for key, value in zip(STAT_KEYS, values, strict=False):
                    stats[key][j] = float(value)
        return stats


def tail_quantile(v: np.ndarray, q: float) -> float:
    """``np.quantile(v, q)`` (linear method) for a 1-D array, without partitioning all of ``v``: the two order
    statistics it interpolates are selected among the values between bounds taken from a strided sample; when
    the bounds miss them (checked by counting), it falls back to a full partition. Exact either way."""
    n = len(v)
    position = q * (n - 1)
    lo = int(np.floor(position))
    ranks = [lo, min(lo + 1, n - 1)]
    sample = np.sort(v[:: max(1, n // 4096)])
    if n < 65536 or len(sample) < 64:
        picked = np.partition(v, ranks)[ranks]
    else:
        margin = 64  # sample positions either side: far more than the sample quantile's spread
        at = lo * len(sample) // n
        low, high = sample[max(at - margin, 0)], sample[min(at + margin, len(sample) - 1)]
        below = int(np.count_nonzero(v < low))
        middle = v[(v >= low) & (v <= high)]
        if below <= ranks[0] and ranks[1] < below + len(middle):
            picked = np.partition(middle, [r - below for r in ranks])[[r - below for r in ranks]]
        else:
            picked = np.partition(v, ranks)[ranks]
    a, b = (float(p) for p in picked)
    return a + (b - a) * (position - lo)


def masked_stats(x: np.ndarray, mask: np.ndarray) -> dict[str, list]:
    """Per-dimension statistics of ``x`` over the rows where ``mask`` is True (see MaskedStats.result)."""
    x, mask = np.asarray(x), np.asarray(mask, bool)
    if x.ndim != 2:
        raise InputError(f"masked_stats: x has shape {x.shape}, expected (N, D)")
    acc = MaskedStats(x.shape[1])
    for start in range(0, max(len(x), 1), 65536):
        acc.update(x[start : start + 65536], mask[start : start + 65536])
    return acc.result()
