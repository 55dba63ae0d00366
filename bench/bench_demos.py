"""Demonstration throughput of ``advdex-eval demos``: recorded frames per second per core (target >= 100), for the
DexH13 grasp_single demonstrations at 96x96, one worker.

Run: ``uv run python bench/bench_demos.py [--episodes 8]`` (about a minute on 2 cores; sets MUJOCO_GL=egl unless
set). The episodes run in this process exactly as a demos worker runs them (as ``advdex_eval.runner.local``'s
``run_local``: the trial loop with the Recorder as its watcher: the 96 px render of camera "main", the hand's
native state, the target's pose, and the compressed .npz of every kept episode written atomically). The policy is
``scripted`` when it imports, else ``random`` with every episode kept (``--keep-failures``), which records the same
arrays.
After one warm-up episode (policy and scene built, renderer made), the steady state over the next episodes:
``frames_per_s`` = frames recorded / wall time, ``frames_per_cpu_s`` = frames / process CPU time (all threads,
Mesa's llvmpipe included: the figure per core when one worker has a core to itself); ``kept`` counts only the
frames of the episodes written (successes). The same episodes without the watcher give the recording's own cost
per frame. The floor of a frame's cost, what no Python can remove: ``physics_ms_per_frame`` (MuJoCo's own timer
of mj_step over the recorded episodes, their reset's settling included) and ``render_cpu_ms_per_frame`` (the
96 px render's CPU time, Mesa's threads included); ``frames_per_cpu_s_bound`` = 1000 / their sum is the most a
core could record with everything else free. Prints one JSON line, with the load average.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import tempfile
import time
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from advdex_eval.demo_recorder import RecordSettings  # noqa: E402
from advdex_eval.demo_run import episode_spec  # noqa: E402
from advdex_eval.demos import DOMAINS  # noqa: E402
from advdex_eval.runner.local import EnvCache, build_watcher, run_one  # noqa: E402
from advdex_eval.runner.plan import Trial  # noqa: E402
from advdex_eval.runner.registry import POLICIES, PolicyContext, build_policy, resolve_policy  # noqa: E402
from advdex_eval.runner.workers import WorkerConfig  # noqa: E402
from advdex_eval.sim.rates import PHYSICS_HZ  # noqa: E402

TASK, EMBODIMENT, SIZE, TARGET = "grasp_single", "dexh13", 96, 100.0


def scripted_available() -> bool:
    entry = POLICIES.get("scripted")
    if entry is None:
        return False
    module, _, name = entry.target.partition(":")
    try:
        getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return False
    return True


class TimedCamera:
    """The Recorder's camera, its calls' CPU time summed in ``cpu_s``."""

    def __init__(self, camera):
        self.camera, self.cpu_s = camera, 0.0

    def __call__(self, env):
        start = time.process_time()
        image = self.camera(env)
        self.cpu_s += time.process_time() - start
        return image

    def close(self) -> None:
        self.camera.close()


def timed(trials, config, policy) -> tuple[list[dict], list[float], list[float], list[float], list[float]]:
    """The records of ``trials`` run as a demos worker runs them (``run_local``, with a policy built once for
    both passes) and, after each, the wall and CPU clocks, the render's CPU time so far and the trial's physics
    time (s)."""
    envs = EnvCache(config, render=getattr(policy, "needs_image", True))
    watcher = build_watcher(config)
    if watcher is not None:
        watcher.images = TimedCamera(watcher.images)
    records, walls, cpus, renders, physics = [], [], [], [], []
    try:
        for trial in trials:
            records.append(run_one(envs, policy, trial, config, None, watcher))
            walls.append(time.perf_counter())
            cpus.append(time.process_time())
            renders.append(watcher.images.cpu_s if watcher is not None else 0.0)
            physics.append(envs.get(trial.spec.task).data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration)
    finally:
        envs.close()
        if watcher is not None:
            watcher.close()
    return records, walls, cpus, renders, physics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=8, help="timed episodes (after one warm-up)")
    parser.add_argument("--time-limit", type=float, default=None, help="shorten the task's limit (s)")
    args = parser.parse_args()
    scripted = scripted_available()
    policy = "scripted" if scripted else "random"
    trials = [Trial(k, k, episode_spec(TASK, 0, k)) for k in range(args.episodes + 1)]
    context = PolicyContext(EMBODIMENT, (TASK,), 10.0, 0)
    with tempfile.TemporaryDirectory(prefix="bench_demos-") as staging:
        settings = RecordSettings(staging, "glove", DOMAINS[EMBODIMENT], keep_failures=not scripted)
        config = WorkerConfig(
            resolve_policy(policy),
            context,
            embodiment=EMBODIMENT,
            image_size=SIZE,
            control_hz=10.0,
            physics_hz=PHYSICS_HZ,
            time_limit_s=args.time_limit,
            watch="advdex_eval.demo_recorder:Recorder",
            watch_argument=settings,
        )
        start = time.perf_counter()
        agent = build_policy(config.policy, context)
        built = time.perf_counter()
        records, walls, cpus, renders, physics = timed(trials, config, agent)
        first_wall = walls[0] - built
        plain_trials = trials[: max(2, len(trials) // 2)]
        plain, plain_walls, plain_cpus, *_ = timed(plain_trials, replace(config, watch=None), agent)
    steady = records[1:]
    frames = sum(r["frames"] for r in steady)
    physics_ms, render_ms = 1000 * sum(physics[1:]) / frames, 1000 * (renders[-1] - renders[0]) / frames
    kept = sum(r["frames"] for r in steady if r.get("file"))
    wall, cpu = walls[-1] - walls[0], cpus[-1] - cpus[0]
    plain_steps = sum(r["steps"] for r in plain[1:])
    plain_wall, plain_cpu = plain_walls[-1] - plain_walls[0], plain_cpus[-1] - plain_cpus[0]
    record = {
        "bench": "demos",
        "task": TASK,
        "embodiment": EMBODIMENT,
        "image_size": SIZE,
        "policy": policy,
        "workers": 1,
        "episodes": len(steady),
        "successes": sum(r["status"] == "success" for r in steady),
        "frames": frames,
        "kept_frames": kept,
        "frames_per_s": round(frames / wall, 1),
        "frames_per_cpu_s": round(frames / cpu, 1),
        "kept_frames_per_s": round(kept / wall, 1),
        "target_frames_per_s": TARGET,
        "meets_target": frames / cpu >= TARGET,
        "ms_per_frame": round(1000 * wall / frames, 2),
        "ms_per_step_without_recording": round(1000 * plain_wall / max(1, plain_steps), 2),
        "cpu_ms_per_step_without_recording": round(1000 * plain_cpu / max(1, plain_steps), 2),
        "physics_ms_per_frame": round(physics_ms, 2),
        "render_cpu_ms_per_frame": round(render_ms, 2),
        "frames_per_cpu_s_bound": round(1000 / (physics_ms + render_ms), 1),
        "policy_build_s": round(built - start, 2),
        "warmup_episode_s": round(first_wall, 2),
        "cpus": os.cpu_count(),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
