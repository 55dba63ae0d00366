"""Loads a ``jaas-map export --format lerobot`` data set with the lerobot package itself and prints what it got.

A manual check, run in the side environment of ``make_lerobot_dataset.py`` (lerobot is no toolkit dependency)::

    /tmp/lerobot-venv/bin/python tests/jaas_map/data/load_with_lerobot.py EXPORTED_DIR
"""

import sys

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

dataset = LeRobotDataset("advdex/jaas_export", root=sys.argv[1])
print(f"episodes {dataset.num_episodes}, frames {dataset.num_frames}, fps {dataset.fps}")
print(f"features {sorted(dataset.features)}")
for index in (0, dataset.num_frames - 1):
    item = dataset[index]
    shapes = {k: tuple(v.shape) for k, v in item.items() if hasattr(v, "shape")}
    print(f"item {index}: task {item['task']!r}, {shapes}")
    if "observation.images.camera" in item:
        image = item["observation.images.camera"].numpy()  # (3, H, W) float in [0, 1]
        print(f"  image mean {np.round(image.mean() * 255, 1)}")
