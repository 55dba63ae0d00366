"""MANO -> JAAS throughput on 1,000,000 frames without images: the mapping alone, and whole conversions
(npz files -> store) through jaas-map's own code path. Prints one JSON line per figure (medians of 3 runs)."""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from advdex_common.embodiments import get_embodiment
from jaas_map.convert import ConvertOptions, convert

FRAMES = 1_000_000
FILES = 20


def timed(fn, repeats: int = 3) -> tuple[list[float], float]:
    """Seconds of each run after one warm-up run, and the warm-up's own seconds."""
    start = time.perf_counter()
    fn()
    cold = time.perf_counter() - start
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - start)
    return runs, cold


def main() -> None:
    rng = np.random.default_rng(0)
    native = np.zeros((FRAMES, 102))
    native[:, :3] = rng.normal(size=(FRAMES, 3)) * 0.1
    native[:, 3:51] = rng.normal(size=(FRAMES, 48)) * 0.4
    mano = get_embodiment("mano")
    runs, cold = timed(lambda: mano.to_jaas(native, ("right",)))
    print(
        json.dumps(
            {
                "bench": "mano_to_jaas_mapping",
                "frames": FRAMES,
                "median_s": statistics.median(runs),
                "frames_per_s": FRAMES / statistics.median(runs),
                "first_run_s": cold,
                "target": 200_000,
            }
        )
    )

    with tempfile.TemporaryDirectory() as tmp:
        per_file = FRAMES // FILES
        for k in range(FILES):
            part = native[k * per_file : (k + 1) * per_file, :51]
            np.savez(
                Path(tmp, f"ep{k:03d}.npz"),
                transl=part[:, :3],
                global_orient=part[:, 3:6],
                hand_pose=part[:, 6:51],
                fps=np.array(30.0),
            )
        options = ConvertOptions(source="mano", overwrite=True, quiet=True)
        runs, cold = timed(lambda: convert([tmp], str(Path(tmp, "out.jaas.zarr")), options))
        print(
            json.dumps(
                {
                    "bench": "mano_npz_to_store",
                    "frames": FRAMES,
                    "files": FILES,
                    "median_s": statistics.median(runs),
                    "frames_per_s": FRAMES / statistics.median(runs),
                    "first_run_s": cold,
                    "target": 200_000,
                }
            )
        )


if __name__ == "__main__":
    main()
