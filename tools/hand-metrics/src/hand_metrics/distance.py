"""Hand-object distance: per sample, the minimum distance between hand keypoints and the object's points."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.spatial import cKDTree

_PROBES = 16  # query points tried first for an upper bound


def _workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _nearest(tree: cKDTree, points: np.ndarray) -> float:
    """Minimum distance from ``points`` to the tree's: a few probes give an upper bound that prunes the rest."""
    stride = max(1, len(points) // _PROBES)
    bound = tree.query(points[::stride], k=1)[0].min()
    if stride == 1 or bound == 0:
        return float(bound)
    return float(min(bound, tree.query(points, k=1, distance_upper_bound=bound)[0].min()))


def min_distances(object_points: np.ndarray, queries: list[tuple[np.ndarray, np.ndarray]]) -> list[np.ndarray]:
    """Per sample and per query set, the minimum Euclidean distance between the set's valid points and the
    sample's finite object points.

    ``object_points``: (M, P, 3); non-finite rows are padding. Each query set is ``(points (M, N, 3),
    valid (M, N))``. Returns one (M,) array per set, NaN where the sample has no valid point or no object point.
    One KD-tree per sample serves every set; samples are shared among threads (scipy releases the GIL for
    much of the work)."""
    m = object_points.shape[0]
    finite = np.isfinite(object_points).all(-1)
    all_finite = finite.all()
    results = [np.full(m, np.nan) for _ in queries]

    def run(samples: range) -> None:
        for i in samples:
            cloud = object_points[i] if all_finite else object_points[i][finite[i]]
            if not len(cloud):
                continue
            tree = cKDTree(cloud, leafsize=64, balanced_tree=False, compact_nodes=False)
            for result, (points, valid) in zip(results, queries, strict=True):
                if valid[i].any():
                    result[i] = _nearest(tree, points[i][valid[i]])

    n_chunks = min(_workers(), m) or 1
    bounds = np.linspace(0, m, n_chunks + 1).astype(int)
    with ThreadPoolExecutor(n_chunks) as pool:
        list(pool.map(run, [range(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]))
    return results
