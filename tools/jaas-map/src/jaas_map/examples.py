"""Small example episodes in each native input format, for the demo, the tests and the docs.

They are synthetic (a hand closing around a ball while the wrist moves toward it), not recorded data."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from advdex_common.embodiments import get_embodiment
from advdex_common.embodiments.mano import MANO_JOINTS

FORMATS = ("mano", "dexh13", "gripper")


def _closure(frames: int, rng: np.random.Generator) -> np.ndarray:
    t = np.linspace(0, 1, frames)
    onset = rng.uniform(0.3, 0.5)
    return np.clip((t - onset) / 0.3, 0, 1)


def _images(frames: int, size: int, rng: np.random.Generator) -> np.ndarray:
    """A textured table with a ball and a hand-coloured blob moving toward it."""
    yy, xx = np.mgrid[0:size, 0:size] / size
    base = np.stack([0.55 + 0.1 * yy, 0.45 + 0.05 * xx, 0.35 + 0 * xx], -1)
    ball = np.array([rng.uniform(0.55, 0.75), rng.uniform(0.4, 0.6)])
    out = np.empty((frames, size, size, 3), np.uint8)
    for k, s in enumerate(np.linspace(0, 1, frames)):
        hand = np.array([0.15, 0.2]) + s * (ball - np.array([0.15, 0.2]) - 0.05)
        img = base.copy()
        img[(yy - ball[0]) ** 2 + (xx - ball[1]) ** 2 < 0.004] = (0.8, 0.1, 0.1)
        img[(yy - hand[0]) ** 2 + (xx - hand[1]) ** 2 < 0.01] = (0.9, 0.7, 0.6)
        out[k] = np.clip(img * 255 + rng.normal(0, 3, img.shape), 0, 255)
    return out


def _ball_points(rng: np.random.Generator, centre: np.ndarray, n: int = 256, radius: float = 0.03) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return (centre + radius * v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32)


def example_episode(fmt: str, seed: int = 0, frames: int = 40, image_size: int = 64) -> dict[str, np.ndarray]:
    """The arrays of one example ``.npz`` of ``fmt`` (mano, dexh13 or gripper)."""
    rng = np.random.default_rng(seed)
    closure = _closure(frames, rng)
    start, goal = np.array([0.0, 0.25, 0.15]), np.array([rng.uniform(0.3, 0.4), rng.uniform(-0.05, 0.05), 0.05])
    s = np.linspace(0, 1, frames)[:, None]
    wrist = start + s * (goal - start)
    orient = np.array([0.0, 0.0, -np.pi / 2]) + np.array([0.0, 0.2, 0.0]) * s
    common = {
        "images": _images(frames, image_size, rng),
        "object_points": _ball_points(rng, goal + np.array([-0.1, -0.03, -0.02])),
        "instruction": np.array("pick up the red ball"),
        "task": np.array("toy_grasp"),
        "fps": np.array(10.0),
    }
    if fmt == "mano":
        pose = np.zeros((frames, 15, 3))
        for k, joint in enumerate(MANO_JOINTS):
            if joint.startswith("thumb"):
                pose[:, k] = closure[:, None] * [0.2, 0.1, 0.6]
            else:
                pose[:, k, 2] = closure * (1.2 if joint.endswith("1") else 1.0)
        pose += rng.normal(0, 0.01, pose.shape)
        return {
            "global_orient": np.broadcast_to(orient, (frames, 3)).copy(),
            "hand_pose": pose.reshape(frames, 45),
            "transl": wrist - np.array([0.0957, 0.0064, 0.0062]),
            "side": np.array("right"),
            "tactile": (closure[:, None] * rng.uniform(0.5, 2.0, (1, 5))).astype(np.float32),
            **common,
        }
    hand = get_embodiment(fmt)
    joints = hand.lower + closure[:, None] * (hand.upper - hand.lower) * 0.8
    if fmt == "gripper":
        joints = hand.upper - closure[:, None] * (hand.upper - hand.lower) * 0.8
    qpos = np.concatenate([wrist, np.broadcast_to(orient, (frames, 3)), joints], axis=1)
    return {"qpos": qpos.astype(np.float64), **common}


def write_examples(fmt: str, out_dir: str | Path, n: int = 2, frames: int = 40) -> list[str]:
    """Write ``n`` example episodes as ``<fmt>_<k>.npz`` files; returns their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in range(n):
        path = out_dir / f"{fmt}_{k:03d}.npz"
        np.savez_compressed(path, **example_episode(fmt, seed=k, frames=frames))
        paths.append(str(path))
    return paths
