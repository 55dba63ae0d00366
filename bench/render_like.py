"""Synthetic frames that compress like simulator renders: lit gradients, a textured table, moving shaded
objects and sensor noise (pure random noise would be incompressible and tell nothing about codecs)."""

from __future__ import annotations

import numpy as np
from scipy.special import ndtri

_GAUSS = ndtri((np.arange(256) + 0.5) / 256)  # uniform byte -> standard normal, by lookup (fast)


def render_like_episode(t: int, h: int = 96, w: int = 96, seed: int = 0, noise: float = 1.0) -> np.ndarray:
    """(t, h, w, 3) uint8 frames of one episode: a static scene with three objects moving smoothly, plus rounded
    Gaussian sensor noise of std ``noise`` grey levels (0 = a clean render)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    sky = rng.uniform(60, 200, 3).astype(np.float32)
    background = sky + (yy[..., None] / h) * rng.uniform(-60, 60, 3) + (xx[..., None] / w) * rng.uniform(-30, 30, 3)
    table = yy >= h * rng.uniform(0.45, 0.6)
    wood = rng.uniform(90, 170, 3) + 12 * np.sin(xx / rng.uniform(2, 5) + 3 * np.sin(yy / 9))[..., None]
    background = np.where(table[..., None], wood, background).astype(np.float32)
    frames = np.empty((t, h, w, 3), np.int16)
    frames[:] = background.astype(np.int16)
    time = np.arange(t, dtype=np.float32)[:, None, None]
    for _ in range(3):
        cx = w * (0.5 + 0.35 * np.sin(time / rng.uniform(20, 60) + rng.uniform(0, 6)))
        cy = h * (0.6 + 0.25 * np.cos(time / rng.uniform(20, 60) + rng.uniform(0, 6)))
        dist2 = ((xx[:1] - cx) ** 2 + (yy[:, :1] - cy) ** 2) / rng.uniform(6, 16) ** 2
        inside = dist2 <= 1.0
        frames[inside] = ((1.0 - 0.5 * dist2[inside])[:, None] * rng.uniform(80, 255, 3)).astype(np.int16)
    if noise:
        lut = np.rint(noise * _GAUSS).astype(np.int16)
        frames += lut[np.frombuffer(rng.bytes(frames.size), np.uint8)].reshape(frames.shape)
    return np.clip(frames, 0, 255).astype(np.uint8, order="C")


def render_like_frames(n: int, episode_len: int = 200, seed: int = 0, noise: float = 1.0) -> list[np.ndarray]:
    """Episodes of 96x96 render-like frames totalling ``n`` frames."""
    lengths = [episode_len] * (n // episode_len) + ([n % episode_len] if n % episode_len else [])
    return [render_like_episode(t, seed=seed + i, noise=noise) for i, t in enumerate(lengths)]
