"""Writes ``lerobot_dataset/``: a LeRobot v3 data set made by the lerobot package itself (0.7.1, Python 3.12).

Run once in a side environment (lerobot is no dependency of the toolkit)::

    uv venv -p 3.12 /tmp/lerobot-venv && VIRTUAL_ENV=/tmp/lerobot-venv uv pip install lerobot==0.7.1
    /tmp/lerobot-venv/bin/python tests/jaas_map/data/make_lerobot_dataset.py

Two episodes (4 and 3 frames, 15 fps, two tasks) of a gripper: ``observation.state`` and ``action`` (8 numbers:
tcp xyz, quaternion xyzw, jaw in mm), and two cameras of 64 x 48 pixels: ``observation.images.top``, a ``video``
feature (mp4, lerobot's default encoder), and ``observation.images.wrist``, an ``image`` feature (PNG bytes
inside the parquet). The same numbers come from ``expected_lerobot_frames`` below, which the tests import, so a
test compares what the reader gives with what lerobot was handed.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

EPISODE_LENGTHS = (4, 3)
TASKS = ("push the cube", "open the drawer")
FPS = 15
HEIGHT, WIDTH = 48, 64
NAMES = ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper_mm"]


def _frame_image(episode: int, t: int, camera: int) -> np.ndarray:
    """Smooth content (a codec keeps it well) whose level differs by 30 between any two frames of the data set
    (7 frames: 20 ... 200), so a wrong frame is far off."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    level = 20 + 30 * (t + EPISODE_LENGTHS[0] * episode)
    image = np.stack([level + x // 4, level + y // 4, np.full_like(x, 60 + 50 * camera)], axis=-1)
    return np.clip(image, 0, 255).astype(np.uint8)


def expected_lerobot_frames() -> list[dict[str, np.ndarray]]:
    """Per episode: ``state``, ``action`` (T, 8) float32, ``top`` and ``wrist`` (T, H, W, 3) uint8, ``task``."""
    rng = np.random.default_rng(0)
    out = []
    for e, length in enumerate(EPISODE_LENGTHS):
        quat = rng.normal(size=(length, 4))
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)  # xyzw, uniform on the rotations
        state = np.column_stack([rng.normal(size=(length, 3)) * 0.1, quat, rng.uniform(0, 80, length)])
        action = state.copy()
        action[:, 7] = np.clip(state[:, 7] - 10, 0, 80)  # the jaw is told to close past what it reached
        action[:, :3] += 0.01
        out.append(
            {
                "state": state.astype(np.float32),
                "action": action.astype(np.float32),
                "task": TASKS[e % len(TASKS)],
                "top": np.stack([_frame_image(e, t, 0) for t in range(length)]),
                "wrist": np.stack([_frame_image(e, t, 1) for t in range(length)]),
            }
        )
    return out


def main(root: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if root.exists():
        shutil.rmtree(root)
    image = {"shape": (HEIGHT, WIDTH, 3), "names": ["height", "width", "channels"]}
    features = {
        "observation.state": {"dtype": "float32", "shape": (8,), "names": NAMES},
        "action": {"dtype": "float32", "shape": (8,), "names": NAMES},
        "observation.images.top": {"dtype": "video", **image},
        "observation.images.wrist": {"dtype": "image", **image},
    }
    dataset = LeRobotDataset.create("advdex/lerobot_fixture", fps=FPS, features=features, root=root, use_videos=True)
    for episode in expected_lerobot_frames():
        for t in range(len(episode["state"])):
            dataset.add_frame(
                {
                    "observation.state": episode["state"][t],
                    "action": episode["action"][t],
                    "observation.images.top": episode["top"][t],
                    "observation.images.wrist": episode["wrist"][t],
                    "task": episode["task"],
                }
            )
        dataset.save_episode()
    dataset.finalize()
    shutil.rmtree(root / "images", ignore_errors=True)  # lerobot's temporary PNGs of the video feature


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("lerobot_dataset"))
