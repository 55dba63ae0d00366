"""Similarity Procrustes alignment (Umeyama 1991), batched over frames."""

from __future__ import annotations

import numpy as np


def align(source: np.ndarray, target: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``source`` (..., K, 3) aligned to ``target`` by the scale s, proper rotation R and translation t that
    minimise ``sum_k w_k |s R x_k + t - y_k|^2`` per frame, with ``weights`` (..., K) >= 0 (all points finite).

    Reflections are excluded (the determinant sign correction of Umeyama). A frame whose weighted source
    points all coincide gets s = 0, i.e. every point moved to the target's weighted centroid."""
    w = weights.astype(np.float64)[..., None]  # (..., K, 1)
    total = np.maximum(w.sum(-2), np.finfo(np.float64).tiny)  # (..., 1)
    mu_x, mu_y = (w * source).sum(-2) / total, (w * target).sum(-2) / total
    xc, yc = source - mu_x[..., None, :], target - mu_y[..., None, :]
    cov = np.matmul((w * yc).swapaxes(-1, -2), xc) / total[..., None]  # sum_k w y x^T
    var_x = (w * xc * xc).sum((-2, -1)) / total[..., 0]
    u, sigma, vt = np.linalg.svd(cov)
    sign = np.ones_like(sigma)
    sign[..., 2] = np.where(np.linalg.det(u) * np.linalg.det(vt) < 0, -1.0, 1.0)
    rotation = (u * sign[..., None, :]) @ vt
    scale = np.divide((sigma * sign).sum(-1), var_x, out=np.zeros_like(var_x), where=var_x > 0)
    return scale[..., None, None] * np.matmul(xc, rotation.swapaxes(-1, -2)) + mu_y[..., None, :]
