"""advdex-train speed and memory on this machine, for the default CPU configuration (the default PolicyConfig:
cnn backbone, 96 x 96 images; batch 64). Prints one JSON line per figure:

- matmul: fp32 matmul throughput (2048^3, torch's threads), the reference for the FLOP utilisation, timed right
  after each training step (so that both see the same load on a shared machine);
- train_step: median time of one optimisation step (forward, backward, clipping, AdamW, EMA) on loaded batches,
  counted FLOPs per step (3 x count_flops: forward + backward) and MFU = FLOPs / time / matmul throughput (the
  median over steps of each step's ratio to the matmul timed after it);
- loader: batches per second the data loader delivers with the default workers, alone, against the step rate;
- train_rss: peak resident memory of ``advdex-train STORE --steps 15`` (the process and its loader workers), and
  the throughput and data wait of that run's last five steps (the real loop, loader workers running beside it).

With ``--reference DIR`` (another checkout with its own ``.venv``, e.g. the commit before a speed change), side
by side with it, alternating run by run so that both see the same load:

- loop_throughput: samples/s of the real loop, ``advdex-train STORE --batch B --set policy.image_size=48`` (the
  default recipe at 48 px), the median over ``--rounds`` runs of each run's logged samples/s after its first
  ``SKIP_LINES`` lines (start-up and compilation); the ratio to the reference;
- convergence: the held-out loss (val_loss_mse) of each checkout after the same number of samples
  (``--converge-steps`` at batch 32), per seed, so that a speed-up is shown not to change what the model learns.

    uv run python bench/bench_train.py                                   # this checkout's figures
    uv run python bench/bench_train.py --reference ../base --store gs40.jaas.zarr   # against the commit before
"""

from __future__ import annotations

import argparse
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


def synthetic_store(path: str, size: int = SIZE) -> str:
    """EPISODES episodes of two domains, smooth JAAS trajectories and size x size images of a moving blob."""
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:size, 0:size] / size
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
    (a @ a).sum().item()  # .item() waits for a GPU
    return time.perf_counter() - start


def timed_steps(trainer: loop.Trainer, n: int = MATMUL_N) -> tuple[list[float], list[float]]:
    """Seconds of each full optimisation step (forward, backward, clipping, AdamW, EMA) on batches loaded
    beforehand, and of an n^3 matmul right after each: on a shared machine both see the same contention."""
    batches = [trainer.batches[k] for k in range(WARMUP + STEPS)]
    a = torch.randn(n, n, device=trainer.info.device)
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


SKIP_LINES = 3  # metrics lines (of 10 steps each) left out of a loop's rate: start-up, warm-up, compilation


def loop_run(checkout: Path, store: str, out: Path, args: list[str]) -> list[dict]:
    """One ``advdex-train`` run of ``checkout`` (its .venv) on ``store``; its metrics lines."""
    exe = checkout / ".venv" / "bin" / "advdex-train"
    command = [str(exe), store, *args, "--set", "policy.image_size=48", "--out", str(out), "--overwrite", "--quiet"]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]


def side_by_side(reference: Path, store: str, tmp: str, batches: list[int], rounds: int, converge_steps: int) -> None:
    """loop_throughput and convergence of this checkout against ``reference`` (see the module docstring)."""
    checkouts = {"this": Path(__file__).resolve().parents[1], "reference": reference.resolve()}
    for batch in batches:
        rates: dict[str, list[float]] = {name: [] for name in checkouts}
        steps = 10 * (SKIP_LINES + 6)
        for _ in range(rounds):
            for name, checkout in checkouts.items():
                lines = loop_run(
                    checkout,
                    store,
                    Path(tmp, f"loop-{name}"),
                    ["--steps", str(steps), "--batch", str(batch), "--log-every", "10", "--eval-every", "100000"],
                )
                rates[name].append(statistics.median(line["samples_per_s"] for line in lines[SKIP_LINES:]))
        medians = {name: statistics.median(r) for name, r in rates.items()}
        print(
            json.dumps(
                {
                    "bench": "loop_throughput",
                    "batch": batch,
                    "image_size": 48,
                    "samples_per_s": medians,
                    "runs": rates,
                    "ratio": medians["this"] / medians["reference"],
                    "target_ratio": 3,
                }
            ),
            flush=True,
        )
    for seed in (0, 1):
        losses = {}
        for name, checkout in checkouts.items():
            lines = loop_run(
                checkout,
                store,
                Path(tmp, f"converge-{name}"),
                ["--steps", str(converge_steps), "--batch", "32", "--seed", str(seed), "--log-every", "50"]
                + ["--eval-every", str(converge_steps // 4)],
            )
            losses[name] = [(line["step"] * 32, line["val_loss_mse"]) for line in lines if "val_loss_mse" in line]
        print(
            json.dumps(
                {
                    "bench": "convergence",
                    "seed": seed,
                    "batch": 32,
                    "samples_and_val_loss": losses,
                    "final_ratio": losses["this"][-1][1] / losses["reference"][-1][1],
                }
            ),
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reference", type=Path, help="another checkout (with .venv) to measure side by side")
    parser.add_argument("--store", help="the store of the side-by-side runs; default a synthetic 48 px one")
    parser.add_argument("--batch", type=int, nargs="+", default=[32, 64])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--converge-steps", type=int, default=1500)
    parser.add_argument("--device", default="cpu", help="the in-process figures' device: cpu, cuda, ...")
    args = parser.parse_args()
    threads = torch.get_num_threads()
    with tempfile.TemporaryDirectory() as tmp:
        if args.reference:
            store = args.store or synthetic_store(f"{tmp}/bench48.zarr", size=48)
            side_by_side(args.reference, store, tmp, args.batch, args.rounds, args.converge_steps)
            return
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
        trainer = loop.Trainer(run, loop.distributed.setup(args.device))
        steps, matmuls = timed_steps(trainer)
        flops, matmul = 3 * count_flops(trainer.model.config, BATCH), 2 * MATMUL_N**3
        seconds, peak = statistics.median(steps), matmul / statistics.median(matmuls)
        mfu = statistics.median(flops / s / (matmul / m) for s, m in zip(steps, matmuls, strict=True))
        print(json.dumps({"bench": "matmul_fp32", "n": MATMUL_N, "threads": threads, "gflops": peak / 1e9}), flush=True)
        print(
            json.dumps(
                {
                    "bench": "train_step",
                    "device": str(trainer.info.device),
                    "precision": "fp32" if trainer.autocast is None else "bf16 autocast",  # MFU: of fp32 matmul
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
