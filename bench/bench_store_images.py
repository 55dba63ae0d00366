"""Store write throughput: the image path through StoreWriter vs the same uint8 frames written straight through
zarr with the same codec and chunks (target ratio >= 0.7), and low-dim throughput for 1,000,000 frames.

Run: ``uv run python bench/bench_store_images.py``; prints one JSON line per measurement: medians of 3 runs,
writer and raw zarr interleaved so that a load change on a shared machine hits both; ratio = median of the
per-pair ratios.
"""

from __future__ import annotations

import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import zarr

from advdex_common.store import Episode, StoreWriter
from advdex_common.store.layout import IMAGE_CHUNK_FRAMES, IMAGE_CODEC

sys.path.insert(0, str(Path(__file__).parent))
from render_like import render_like_frames  # noqa: E402

REPEATS = 3


def episodes_for(images: list[np.ndarray] | None, lengths: list[int], native_dim: int, seed: int = 0) -> list[Episode]:
    """Episodes with smooth right-hand trajectories (left hand masked out) and, optionally, the given images."""
    rng = np.random.default_rng(seed)
    episodes = []
    for i, n in enumerate(lengths):
        t = np.arange(n, dtype=np.float32)[:, None]
        jaas = np.zeros((n, 108), np.float32)
        jaas[:, :54] = np.sin(t / rng.uniform(20, 200, 54) + rng.uniform(0, 6, 54)) + rng.normal(0, 1e-3, (n, 54))
        mask = np.zeros((n, 108), bool)
        mask[:, :54] = True
        native = np.resize(jaas[:, :54], (n, native_dim)).copy()
        image = images[i] if images is not None else None
        episodes.append(Episode(jaas, mask, native, "human_glove", "pick", "pick up the cup", image=image))
    return episodes


def time_it(fn, *args) -> float:
    root = Path(tempfile.mkdtemp())
    try:
        start = time.perf_counter()
        fn(root, *args)
        return time.perf_counter() - start
    finally:
        shutil.rmtree(root)


def via_writer(root: Path, episodes: list[Episode]) -> None:
    with StoreWriter(str(root / "w.zarr"), embodiment="mano", fps=30) as writer:
        for episode in episodes:
            writer.add(episode)


def via_zarr(root: Path, images: np.ndarray) -> None:
    array = zarr.create_array(
        zarr.storage.LocalStore(root / "raw.zarr"),
        shape=images.shape,
        dtype=np.uint8,
        chunks=(IMAGE_CHUNK_FRAMES, *images.shape[1:]),
        compressors=IMAGE_CODEC,
    )
    array[:] = images


def bench_images(n: int, noise: float) -> dict:
    frames = render_like_frames(n, noise=noise)
    episodes = episodes_for(frames, [len(f) for f in frames], native_dim=102)
    stacked = np.concatenate(frames)
    pairs = [(time_it(via_zarr, stacked), time_it(via_writer, episodes)) for _ in range(REPEATS)]  # interleaved
    raw_s, writer_s = (statistics.median(p[i] for p in pairs) for i in (0, 1))
    return {
        "bench": "image_write",
        "frames": n,
        "image": list(stacked.shape[1:]),
        "noise": noise,
        "codec": IMAGE_CODEC.to_dict(),
        "chunk_frames": IMAGE_CHUNK_FRAMES,
        "writer_fps": round(n / writer_s),
        "raw_zarr_fps": round(n / raw_s),
        "ratio": round(statistics.median(raw / writer for raw, writer in pairs), 3),
    }


def bench_lowdim(n: int, episode_len: int = 200) -> dict:
    episodes = episodes_for(None, [episode_len] * (n // episode_len), native_dim=102)
    seconds = statistics.median(time_it(via_writer, episodes) for _ in range(REPEATS))
    return {
        "bench": "lowdim_write",
        "frames": n,
        "episode_len": episode_len,
        "native_dim": 102,
        "seconds": round(seconds, 2),
        "fps": round(n / seconds),
    }


def main() -> None:
    print(json.dumps(bench_images(20_000, noise=0.0)), flush=True)  # clean renders: the codec is fastest here
    print(json.dumps(bench_images(10_000, noise=1.0)), flush=True)  # camera-like sensor noise
    print(json.dumps(bench_lowdim(1_000_000)), flush=True)


if __name__ == "__main__":
    main()
