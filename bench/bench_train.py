"""advdex-train speed and memory on this machine, for the default CPU configuration (the default PolicyConfig:
tiny backbone, 96 x 96 images; batch 64). Prints one JSON line per figure:

- matmul: fp32 matmul throughput (2048^3, torch's threads), the reference for the FLOP utilisation, timed right
  after each training step (so that both see the same load on a shared machine);
- train_step: median time of one optimisation step (forward, backward, clipping, AdamW, EMA) on loaded batches,
  counted FLOPs per step (3 x count_flops: forward + backward) and MFU = FLOPs / time / matmul throughput (the
  median over steps of each step's ratio to the matmul timed after it);
- loader: batches per second the data loader delivers with the default workers, alone, against the step rate;
- train_rss: peak resident memory of ``advdex-train STORE --steps 15`` (the process and its loader workers), and
  the throughput and data wait of that run's last five steps (the real loop, loader workers running beside it).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import torch

from advdex_common.jaas import JAAS_DIM
from advdex_common.store import Episode, write_store
from advdex_policy import count_flops
from advdex_train import loop
from advdex_train.config import MixtureEntry, TrainConfig
from advdex_train.data import loader
from advdex_train.recipes import get_recipe

EPISODES, FRAMES, SIZE, BATCH = 24, 100, 96, 64
STEPS, WARMUP = 10, 5  # the first steps are slow (allocator and oneDNN warm-up)
MATMUL_N = 2048
RSS_STEPS = 15


def synthetic_store(path: str) -> str:
    """EPISODES episodes of two domains, smooth JAAS trajectories and 96 x 96 images of a moving blob."""
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:SIZE, 0:SIZE] / SIZE
    episodes = []
    for e in range(EPISODES):
        t = np.linspace(0, 1, FRAMES)[:, None]
        jaas = 0.3 * np.sin(2 * np.pi * (t * rng.uniform(0.5, 1.5, JAAS_DIM) + rng.uniform(0, 1, JAAS_DIM)))
        centre = rng.uniform(0.2, 0.8, 2) + 0.2 * t * rng.normal(size=2)
        blob = (yy[None] - centre[:, :1, None]) ** 2 + (xx[None] - centre[:, 1:, None]) ** 2 < 0.01
        image = np.stack([0.5 + 0.2 * yy, 0.4 + 0.1 * xx, 0.3 + 0 * xx], -1)[None] * np.ones((FRAMES, 1, 1, 1))
        image[blob] = (0.9, 0.6, 0.5)
        domain = ("human_glove", "gripper")[e % 2]
        episodes.append(
            Episode(
                jaas=jaas.astype(np.float32),
                jaas_mask=np.ones((FRAMES, JAAS_DIM), bool),
                native=np.zeros((FRAMES, 7), np.float32),
                domain=domain,
                task="bench",
                instruction=f"bench {domain}",
                image=(image * 255).astype(np.uint8),
            )
        )
    return write_store(path, episodes, embodiment="mano", fps=10.0)


def matmul_seconds(a: torch.Tensor) -> float:
    start = time.perf_counter()
    a @ a
    return time.perf_counter() - start


def timed_steps(trainer: loop.Trainer, n: int = MATMUL_N) -> tuple[list[float], list[float]]:
    """Seconds of each full optimisation step (forward, backward, clipping, AdamW, EMA) on batches loaded
    beforehand, and of an n^3 matmul right after each: on a shared machine both see the same contention."""
    batches = [trainer.batches[k] for k in range(WARMUP + STEPS)]
    a = torch.randn(n, n)
    matmul_seconds(a)
    steps, matmuls = [], []
    for k, batch in enumerate(batches):
        start = time.perf_counter()
        trainer._train_step(k, batch)
        trainer.optimizer.step()
        trainer.optimizer.zero_grad(set_to_none=True)
        trainer.ema.update(k)
        if k >= WARMUP:
            steps.append(time.perf_counter() - start)
            matmuls.append(min(matmul_seconds(a) for _ in range(2)))
    return steps, matmuls


def loader_rate(trainer: loop.Trainer, workers: int, n: int = 24) -> float:
    batches = iter(loader(trainer.batches, 0, n + 2, workers))
    next(batches), next(batches)  # workers started, queue primed
    start = time.perf_counter()
    for _ in range(n):
        next(batches)
    return n / (time.perf_counter() - start)


def tree_rss(pid: int) -> int:
    """Resident bytes of ``pid`` and its descendants (shared pages counted in each: an upper bound)."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        try:
            status = Path(f"/proc/{p}/status").read_text()
            total += int(next(line.split()[1] for line in status.splitlines() if line.startswith("VmRSS"))) * 1024
            for task in Path(f"/proc/{p}/task").iterdir():
                todo += [int(c) for c in (task / "children").read_text().split()]
        except (FileNotFoundError, ProcessLookupError, StopIteration):
            continue
    return total


def peak_rss(command: list[str]) -> tuple[int, float]:
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak, start = 0, time.perf_counter()

    def sample():
        nonlocal peak
        while process.poll() is None:
            peak = max(peak, tree_rss(process.pid))
            time.sleep(0.1)

    thread = threading.Thread(target=sample)
    thread.start()
    code = process.wait()
    thread.join()
    if code:
        sys.exit(f"{' '.join(command)} failed with exit code {code}")
    return peak, time.perf_counter() - start


def main() -> None:
    threads = torch.get_num_threads()
    with tempfile.TemporaryDirectory() as tmp:
        url = synthetic_store(f"{tmp}/bench.zarr")
        cfg = TrainConfig()
        run = loop.Run(
            recipe=get_recipe("ours"),
            train=cfg,
            policy={},
            mixture=[MixtureEntry(url)],
            out=Path(tmp, "ckpt"),
            quiet=True,
        )
        trainer = loop.Trainer(run, loop.distributed.setup("cpu"))
        steps, matmuls = timed_steps(trainer)
        flops, matmul = 3 * count_flops(trainer.model.config, BATCH), 2 * MATMUL_N**3
        seconds, peak = statistics.median(steps), matmul / statistics.median(matmuls)
        mfu = statistics.median(flops / s / (matmul / m) for s, m in zip(steps, matmuls, strict=True))
        print(json.dumps({"bench": "matmul_fp32", "n": MATMUL_N, "threads": threads, "gflops": peak / 1e9}), flush=True)
        print(
            json.dumps(
                {
                    "bench": "train_step",
                    "batch": BATCH,
                    "image_size": trainer.model.config.image_size,
                    "median_s": seconds,
                    "samples_per_s": BATCH / seconds,
                    "gflop_per_step": flops / 1e9,
                    "mfu": mfu,
                    "target_mfu": 0.35,
                }
            ),
            flush=True,
        )
        rate = loader_rate(trainer, cfg.workers)
        ratio = rate * seconds
        print(
            json.dumps(
                {
                    "bench": "loader",
                    "workers": cfg.workers,
                    "batches_per_s": rate,
                    "steps_per_s": 1 / seconds,
                    "ratio": ratio,
                    "target_ratio": 3,
                }
            ),
            flush=True,
        )
        exe = str(Path(sys.executable).with_name("advdex-train"))
        rss, wall = peak_rss(
            [exe, url, "--steps", str(RSS_STEPS), "--log-every", "5", "--out", f"{tmp}/rss", "--quiet"]
        )
        last = json.loads(Path(tmp, "rss", "metrics.jsonl").read_text().splitlines()[-1])  # steps 11-15 of the loop
        print(
            json.dumps(
                {
                    "bench": "train_rss",
                    "steps": RSS_STEPS,
                    "workers": cfg.workers,
                    "peak_rss_gb": rss / 1e9,
                    "wall_s": wall,
                    "target_gb": 4.0,
                    "loop_samples_per_s": last["samples_per_s"],
                    "loop_data_wait_s": last["data_wait_s"],
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
