"""Does a checkpoint's cognition token z_t say where the target object is? A ridge regression from z_t to the
target's initial (x, y) (the store's ``object_pose`` at the episode's first frame), fitted on the windows of a
training store and scored on a held-out one, beside predicting the training mean (docs/policy.md, "What made it
learn"). z_t comes from ``advdex-train features``, run here as a user runs it.

    uv run python bench/probe_localisation.py --ckpt CKPT --train TRAIN.jaas.zarr --held HELD.jaas.zarr
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import zarr
from sklearn.linear_model import RidgeCV


def features(ckpt: str, store: str, out: Path) -> dict[str, np.ndarray]:
    subprocess.run(
        ["advdex-train", "features", store, "--ckpt", ckpt, "--out", str(out), "--overwrite"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    with np.load(out) as f:
        return {k: f[k] for k in ("z", "episode")}


def initial_xy(store: str, episodes: np.ndarray) -> np.ndarray:
    group = zarr.open_group(store, mode="r")
    ends = group["meta/episode_ends"][:]
    starts = np.concatenate([[0], ends[:-1]])
    return group["data/object_pose"][:][starts[episodes], :2]


def median_cm(predicted: np.ndarray, truth: np.ndarray) -> float:
    return round(float(np.median(np.linalg.norm(predicted - truth, axis=1))) * 100, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True)
    parser.add_argument("--train", required=True, help="the store the checkpoint was trained on")
    parser.add_argument("--held", required=True, help="a store of other scenes")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        train = features(args.ckpt, args.train, Path(tmp) / "train.npz")
        held = features(args.ckpt, args.held, Path(tmp) / "held.npz")
    y_train, y_held = initial_xy(args.train, train["episode"]), initial_xy(args.held, held["episode"])
    probe = RidgeCV(alphas=np.logspace(-3, 3, 13)).fit(train["z"], y_train)
    mean = y_train.mean(0, keepdims=True)
    print(
        json.dumps(
            {
                "probe_cm": {
                    "train": median_cm(probe.predict(train["z"]), y_train),
                    "held": median_cm(probe.predict(held["z"]), y_held),
                },
                "mean_cm": {"train": median_cm(mean, y_train), "held": median_cm(mean, y_held)},
                "r2": {
                    "train": round(probe.score(train["z"], y_train), 2),
                    "held": round(probe.score(held["z"], y_held), 2),
                },
                "windows": {"train": len(y_train), "held": len(y_held)},
            }
        )
    )


if __name__ == "__main__":
    main()
