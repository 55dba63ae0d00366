"""Throughput of ``advdex-eval predict`` (samples/s) with the default PolicyConfig (tiny backbone, 96 x 96
images, H = 16, 10 DDIM steps) at batch sizes 1, 16 and 64, through ``advdex_eval.predict.predict_store`` as the
CLI calls it: reading the windows and images (in the read-ahead thread), the batched model calls and the
ground-truth assembly. samples/s = samples / the prediction loop's time (``predict_s``); loading the checkpoint and
writing the prediction store are in ``wall_s`` (both passes of a run; the sentence encoder loads once per process,
before the first run).

Run: ``uv run python bench/bench_predict.py`` (under a minute on 2 quiet cores). The store: 4 episodes x 64 frames
of render-like 96 px images with a 54-slot right hand; the checkpoint: a freshly initialised model (the cost of a
forward pass does not depend on the weights). Batch 64 (the CLI's default) on every frame (256 samples) at
torch's default thread count and at 1 thread; batch 16 (256 samples) and batch 1 (every 2nd frame, 128 samples,
the per-step cost of a trial) at 1 thread; after one warm-up call, each run twice. Prints one JSON line per run
with both passes' samples/s, the better one as the figure, and the machine's 1-minute load average: the machine
is shared, and when other jobs hold a core torch's two threads stall at every parallel region (docs/policy.md),
so a figure is only meaningful with its load.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from render_like import render_like_episode

from advdex_common.store import Episode, open_store, write_store
from advdex_eval.predict import predict_store
from advdex_policy import AdvDexPolicy, PolicyConfig, save_checkpoint

EPISODES, FRAMES = 4, 64
RUNS = ((64, 1, None), (64, 1, 1), (16, 1, 1), (1, 2, 1))  # (batch size, every, torch threads)
REPEATS = 2


def make_store(url: str) -> str:
    rng = np.random.default_rng(0)
    episodes = []
    for e in range(EPISODES):
        t = np.linspace(0, 1, FRAMES)[:, None]
        jaas = np.zeros((FRAMES, 108), np.float32)
        jaas[:, :54] = 0.3 * np.sin(2 * np.pi * (t * rng.uniform(0.5, 1.5, 54) + rng.uniform(0, 1, 54)))
        mask = np.zeros((FRAMES, 108), bool)
        mask[:, :54] = True
        episodes.append(
            Episode(
                jaas=jaas,
                jaas_mask=mask,
                native=np.zeros((FRAMES, 51), np.float32),
                domain="human_glove",
                task="toy",
                instruction=f"task number {e}",
                image=render_like_episode(FRAMES, seed=e),
            )
        )
    return write_store(url, episodes, embodiment="mano", fps=30.0)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        store = make_store(str(Path(tmp) / "bench.zarr"))
        model = AdvDexPolicy(PolicyConfig(), open_store(store).stats, ["human_glove", "dexh13"])
        ckpt = str(save_checkpoint(Path(tmp) / "ckpt", model, extra_config={}))
        del model
        predict_store(ckpt, store, str(Path(tmp) / "warm.zarr"), every=16, batch_size=16, device="cpu")
        for batch, every, threads in RUNS:
            passes, start = [], time.perf_counter()
            for _ in range(REPEATS):
                summary = predict_store(
                    ckpt,
                    store,
                    str(Path(tmp) / "p.zarr"),
                    every=every,
                    batch_size=batch,
                    device="cpu",
                    threads=threads,
                    overwrite=True,
                )
                passes.append(summary["samples_per_s"])
            best = max(passes)
            record = {
                "bench": "predict",
                "batch_size": batch,
                "torch_threads": summary["threads"],
                "samples": summary["n_samples"],
                "samples_per_s": best,
                "ms_per_sample": round(1e3 / best, 2),
                "passes_samples_per_s": passes,
                "wall_s": round(time.perf_counter() - start, 2),
                "load_avg_1min": round(os.getloadavg()[0], 2),
            }
            print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
