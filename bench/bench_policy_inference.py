"""Policy speed on this machine, default PolicyConfig: one action chunk for batch 1 (backbone once + 10 DDIM
steps) and its two parts, at 1 thread and at torch's default thread count; the float32 matmul throughput; and,
for reference, one training model pass (forward + backward, batch 64, 96x96) as model FLOP utilisation.
Prints one JSON line per figure, with the machine's 1-minute load average: on a shared 2-core machine other
processes slow everything, and torch's 2 threads far more than 1 (each parallel region waits for a core)."""

from __future__ import annotations

import json
import os
import resource
import statistics
import time

import numpy as np
import torch

from advdex_common.store import masked_stats
from advdex_policy import AdvDexPolicy, PolicyConfig, count_flops

CALLS = 50
WARMUP = 10
TARGET_MS = 25.0
TARGET_MFU = 0.35


def median_ms(fn, calls: int = CALLS, warmup: int = WARMUP) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def matmul_gflops(n: int) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    return 2 * n**3 / median_ms(lambda: a @ b, calls=10, warmup=2) * 1e-6


def make_model(config: PolicyConfig) -> AdvDexPolicy:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(1000, 108)).astype(np.float32)
    mask = np.zeros((1000, 108), bool)
    mask[:, :54] = True
    return AdvDexPolicy(config, masked_stats(x, mask), ["human_glove", "dexh13"])


def batch_of(size: int, config: PolicyConfig) -> dict:
    mask = torch.zeros(size, 108, dtype=torch.bool)
    mask[:, :54] = True
    return {
        "image": torch.randint(0, 256, (size, config.image_size, config.image_size, 3), dtype=torch.uint8),
        "instruction": ["pick up the red ball", "open the drawer"] * (size // 2) + ["pour water"] * (size % 2),
        "state": torch.randn(size, 108),
        "state_mask": mask,
        "action": torch.randn(size, config.horizon, 108),
        "action_mask": mask[:, None].repeat(1, config.horizon, 1),
        "is_pad": torch.zeros(size, config.horizon, dtype=torch.bool),
        "domain": torch.arange(size) % 2,
    }


def main() -> None:
    default_threads = torch.get_num_threads()
    config = PolicyConfig()
    model = make_model(config).eval()
    b = batch_of(1, config)
    state = model.state_input(b["state"], b["state_mask"])
    mask = model.action_mask(b["state_mask"])
    generator = torch.Generator().manual_seed(0)
    args = (b["image"], b["instruction"], b["state"], b["state_mask"], generator)
    with torch.inference_mode():
        z = model.encode(b["image"], b["instruction"])
    for threads in sorted({1, default_threads}, reverse=True):
        torch.set_num_threads(threads)
        gflops = matmul_gflops(2048)
        with torch.inference_mode():
            chunk = median_ms(lambda: model.sample(*args))
            backbone = median_ms(lambda: model.encode(b["image"], b["instruction"]))
            denoise = median_ms(lambda: model.denoise(z, state, mask, generator))
        record = {
            "bench": "policy_inference_chunk",
            "threads": threads,
            "median_ms": round(chunk, 2),
            "backbone_ms": round(backbone, 2),
            "denoise_ms": round(denoise, 2),
            "ddim_steps": config.sample_steps,
            "target_ms": TARGET_MS,
            "meets_target": chunk <= TARGET_MS,
            "calls": CALLS,
            "matmul_2048_gflops": round(gflops, 1),
            "load_avg_1min": os.getloadavg()[0],
        }
        print(json.dumps(record), flush=True)

    torch.set_num_threads(default_threads)
    model.train()
    train = batch_of(64, config)
    flops = 3 * count_flops(config, 64)

    def step() -> None:
        model.zero_grad(set_to_none=True)
        model.losses(train, adv_lambda=0.1)["loss"].backward()

    step_ms = median_ms(step, calls=3, warmup=1)
    gflops = matmul_gflops(2048)
    achieved = flops / step_ms * 1e-6
    record = {
        "bench": "policy_training_model_pass",
        "threads": default_threads,
        "batch": 64,
        "image_size": config.image_size,
        "step_ms": round(step_ms, 1),
        "gflop_per_step": round(flops / 1e9, 1),
        "achieved_gflops": round(achieved, 1),
        "matmul_2048_gflops": round(gflops, 1),
        "mfu": round(achieved / gflops, 3),
        "target_mfu": TARGET_MFU,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024,
        "load_avg_1min": os.getloadavg()[0],
    }
    print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
