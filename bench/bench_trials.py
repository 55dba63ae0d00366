"""Trial throughput of advdex-eval's runner with 1 and 2 worker processes on the same trial list, and the ratio
(target >= 1.7): the 20 push_cube trials, random policy, an 8 s time limit, through run_pool as the CLI uses it.

Run: ``uv run python bench/bench_trials.py`` (about 2 minutes on 2 cores). Each pass starts fresh workers; the
throughput is the steady state, (n - W) / (time of the last result - time of the W-th result) with W workers,
so the workers' start (importing torch and MuJoCo, several seconds) and their first env build are left out; the
whole pass's wall time, start included, is reported beside it. Passes alternate between 1 and 2 workers, 3 each,
and the ratio is the median over the (1, 2) pairs, so a load change on a shared machine hits both alike. Beside
each pass, the machine's own ceiling: a pure-Python loop in 1 and in 2 spawned processes (well under 2 there
means other jobs hold a core, and no runner can reach 1.7). Without rendering by default (the random policy
needs no image); ``--render`` measures policies that see the 96 px camera image (Mesa's llvmpipe threads then
compete with the second worker). Prints one JSON line per worker count and one with the ratios and the load.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import statistics
import time

from advdex_eval.runner.plan import build_plan
from advdex_eval.runner.policies import RandomPolicy
from advdex_eval.runner.registry import PolicyContext, PolicySpec
from advdex_eval.runner.workers import WorkerConfig, run_pool, worker_threads
from advdex_eval.tasks import protocol

TASK, TIME_LIMIT_S, REPEATS, TARGET = "push_cube", 8.0, 3, 1.7


class RenderedRandom(RandomPolicy):
    """The random policy, asking for the camera image as a trained model does."""

    needs_image = True


def burn(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i
    return total


def ceiling(pool, n: int = 5_000_000) -> float:
    """Throughput of 2 processes over 1 on a CPU-bound loop (the pool's workers already started)."""
    start = time.perf_counter()
    pool.map(burn, [n])
    one = time.perf_counter() - start
    start = time.perf_counter()
    pool.map(burn, [n, n], chunksize=1)
    return 2 * one / (time.perf_counter() - start)


def one_pass(trials, workers: int, render: bool) -> dict:
    target = "bench_trials:RenderedRandom" if render else "advdex_eval.runner.policies:RandomPolicy"
    config = WorkerConfig(
        PolicySpec("random", target),
        PolicyContext("dexh13", (TASK,), 10.0, 0),
        time_limit_s=TIME_LIMIT_S,
        threads=worker_threads(workers),
    )
    start, stamps = time.perf_counter(), []
    for record in run_pool(trials, config, workers, timeout_s=600):
        if record["status"] == "error":
            raise RuntimeError(f"trial {record['index']} failed: {record['reason']}")
        stamps.append(time.perf_counter())
    return {
        "steady_trials_per_s": (len(stamps) - workers) / (stamps[-1] - stamps[workers - 1]),
        "wall_s": stamps[-1] - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--render", action="store_true", help="policies that see the camera image")
    args = parser.parse_args()
    trials = build_plan([TASK], None, lambda t: protocol(t, seed=0))
    runs: dict[int, list[dict]] = {1: [], 2: []}
    ceilings = []
    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(burn, [2_000_000] * 2, chunksize=1)  # both workers started and warm
        for _ in range(REPEATS):
            for workers in runs:
                runs[workers].append(one_pass(trials, workers, args.render))
                ceilings.append(ceiling(pool))
    for workers, passes in runs.items():
        print(
            json.dumps(
                {
                    "bench": "trials_throughput",
                    "task": TASK,
                    "trials": len(trials),
                    "workers": workers,
                    "render": args.render,
                    "time_limit_s": TIME_LIMIT_S,
                    "median_trials_per_s": round(statistics.median(p["steady_trials_per_s"] for p in passes), 3),
                    "median_wall_s": round(statistics.median(p["wall_s"] for p in passes), 2),
                    "runs_trials_per_s": [round(p["steady_trials_per_s"], 3) for p in passes],
                }
            ),
            flush=True,
        )
    # each 2-worker pass over the 1-worker pass just before it (the same load, mostly)
    pairs = zip(runs[1], runs[2], strict=True)
    ratio = statistics.median(b["steady_trials_per_s"] / a["steady_trials_per_s"] for a, b in pairs)
    print(
        json.dumps(
            {
                "bench": "trials_speedup_2_vs_1_workers",
                "render": args.render,
                "ratio": round(ratio, 3),
                "target": TARGET,
                "meets_target": ratio >= TARGET,
                "machine_ceiling_ratio": round(statistics.median(ceilings), 3),
                "cpus": os.cpu_count(),
                "load_avg_1min": round(os.getloadavg()[0], 2),
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
