"""Codec x chunk sweep for data/image on render-like 96x96 RGB frames (clean, and with sensor noise): write
throughput (median of 3), compressed size / raw size, median latency of reading one random frame.

Run: ``uv run python bench/sweep_image_codecs.py [n_frames]``; prints one JSON line per configuration.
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
from zarr.codecs import BloscCodec, ZstdCodec

sys.path.insert(0, str(Path(__file__).parent))
from render_like import render_like_frames  # noqa: E402

CODECS = {
    "zstd-1": ZstdCodec(level=1),
    "zstd-3": ZstdCodec(level=3),
    "blosc-lz4-noshuffle-5": BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle"),
    "blosc-lz4-bitshuffle-5": BloscCodec(cname="lz4", clevel=5, shuffle="bitshuffle"),
    "blosc-zstd-noshuffle-3": BloscCodec(cname="zstd", clevel=3, shuffle="noshuffle"),
}
CHUNKS = (1, 4, 16, 64)


def measure(images: np.ndarray, codec, chunk: int, root: Path, shard: int | None = None) -> dict:
    path = root / "a.zarr"
    write_s = []
    for _ in range(3):
        shutil.rmtree(path, ignore_errors=True)
        start = time.perf_counter()
        arr = zarr.create_array(
            zarr.storage.LocalStore(path),
            shape=images.shape,
            dtype="uint8",
            chunks=(chunk, *images.shape[1:]),
            shards=(shard, *images.shape[1:]) if shard else None,
            compressors=codec,
        )
        arr[:] = images
        write_s.append(time.perf_counter() - start)
    size = sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
    arr = zarr.open_array(zarr.storage.LocalStore(path, read_only=True))
    rng = np.random.default_rng(0)
    latencies = []
    for i in rng.integers(0, len(images), 200):
        t0 = time.perf_counter()
        arr[int(i)]
        latencies.append(time.perf_counter() - t0)
    return {
        "write_fps": round(len(images) / statistics.median(write_s)),
        "ratio": round(size / images.nbytes, 3),
        "read_ms": round(1e3 * float(np.median(latencies)), 3),
    }


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 3000
    for noise in (0.0, 1.0):
        images = np.concatenate(render_like_frames(n, noise=noise))
        with tempfile.TemporaryDirectory() as tmp:
            for name, codec in CODECS.items():
                for chunk, shard in [(c, None) for c in CHUNKS] + [(1, 256), (4, 256)]:
                    row = measure(images, codec, chunk, Path(tmp), shard)
                    print(json.dumps({"noise": noise, "codec": name, "chunk": chunk, "shard": shard, **row}))


if __name__ == "__main__":
    main()
