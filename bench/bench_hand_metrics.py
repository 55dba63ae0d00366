"""Speed of hand-metrics: 10,000 samples x 16 frames x 21 keypoints against 4,096-point object clouds.

Prints JSON lines: the median of 3 runs of ``hand_metrics.evaluate`` on in-memory keypoints (every metric,
validation included) with ``--bootstrap 0`` and ``1000``, their ratio, and the d_h-o share. Under 2 minutes.
"""

from __future__ import annotations

import functools
import json
import os
import statistics
import time

import numpy as np

from advdex_common.skeleton import mano_template
from hand_metrics import evaluate, from_arrays
from hand_metrics.distance import min_distances

M, H, P, REPEATS = 10_000, 16, 4096, 3


def synthetic(seed: int = 0):
    """Hands approaching a 4 cm ball-shaped object: the canonical template moved along a straight line from
    about 10 cm away, predictions = ground truth + 1 cm noise, object surfaces sampled with 4,096 points."""
    rng = np.random.default_rng(seed)
    template = mano_template().template_keypoints() - mano_template().j0()
    centre = rng.normal(scale=0.2, size=(M, 1, 1, 3))
    start = centre + 0.1 * rng.normal(size=(M, 1, 1, 3)) / np.sqrt(3)
    path = start + (centre - start) * np.linspace(0.0, 0.8, H)[None, :, None, None]
    gt = (path + template).astype(np.float32)
    pred = gt + rng.normal(scale=0.01, size=gt.shape).astype(np.float32)
    surface = rng.normal(size=(M, P, 3)).astype(np.float32)
    surface *= 0.04 / np.linalg.norm(surface, axis=-1, keepdims=True)
    return pred, gt, surface + centre[:, 0].astype(np.float32), gt[:, 0]


def evaluate_arrays(pred, gt, *, bootstrap: int, **optional) -> dict:
    """All metrics from in-memory arrays, validation included (what the CLI does after reading the file)."""
    return evaluate(from_arrays(pred, gt, **optional), bootstrap=bootstrap)


def median_seconds(fn) -> tuple[float, float]:
    """Median wall-clock and CPU seconds (all threads) of REPEATS calls; CPU time shows what other jobs on a
    shared machine take from the wall-clock figure."""
    wall, cpu = [], []
    for _ in range(REPEATS):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def main() -> None:
    pred, gt, objects, state = synthetic()
    shape = {"samples": M, "frames": H, "keypoints": 21, "object_points": P, "cpus": os.cpu_count()}
    seconds = {}
    for n in (0, 1000):
        run = functools.partial(evaluate_arrays, pred, gt, object_points=objects, state_keypoints=state, bootstrap=n)
        seconds[n], cpu = median_seconds(run)
        timing = {"median_s": round(seconds[n], 3), "median_cpu_s": round(cpu, 3)}
        print(json.dumps({"bench": "hand_metrics.evaluate", "bootstrap": n} | timing | shape), flush=True)
    print(json.dumps({"bench": "hand_metrics.bootstrap_ratio", "ratio": round(seconds[1000] / seconds[0], 3)}))
    fingers = pred[:, :, 1:].reshape(M, -1, 3)
    valid = np.ones(fingers.shape[:2], bool)
    wall, cpu = median_seconds(lambda: min_distances(objects, [(fingers, valid)]))
    timing = {"median_s": round(wall, 3), "median_cpu_s": round(cpu, 3)}
    print(json.dumps({"bench": "hand_metrics.d_ho_kdtree"} | timing | shape), flush=True)


if __name__ == "__main__":
    main()
