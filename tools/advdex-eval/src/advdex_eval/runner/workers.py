"""Trials in worker processes, started with 'spawn' (MuJoCo's GL contexts and torch are not fork-safe). Each
worker builds the policy once and one environment per task, reused across that task's trials. A trial that
crashes its worker, or runs past the timeout (the worker is killed), is recorded as an error with the reason;
the worker is replaced and the run goes on."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any

from advdex_common.errors import InputError
from advdex_common.signals import die_with_parent
from advdex_common.threads import thread_share
from advdex_eval.runner.execute import error_record
from advdex_eval.runner.local import EnvCache, build_watcher, run_one
from advdex_eval.runner.perturb import Perturbation
from advdex_eval.runner.plan import Trial
from advdex_eval.runner.registry import PolicyContext, PolicySpec, build_policy
from advdex_eval.sim.rates import PHYSICS_HZ

STARTUP_TIMEOUT_S = 300.0  # to import torch and load the policy
# Ctrl-C and a scheduler's SIGTERM reach the whole process group: the parent handles them and stops the workers
PARENT_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@dataclass(frozen=True)
class WorkerConfig:
    """Everything a worker needs, picklable."""

    policy: PolicySpec
    context: PolicyContext
    embodiment: str = "dexh13"
    variant: str = "default"
    image_size: int = 96
    control_hz: float = 10.0
    physics_hz: float = PHYSICS_HZ
    replan: int = 8
    time_limit_s: float | None = None  # shortens the tasks' limits (tests, smoke runs)
    video: int = 0  # record the first N trials of each task
    video_size: int = 256  # pixels, square
    video_dir: str | None = None
    env_target: str = "advdex_eval.env:TaskEnv"
    threads: int = 1  # torch threads per worker
    perturb: Perturbation = Perturbation()  # perturbed execution (demos' --perturb; scale 0: none; runner.perturb)
    grasp_margin: float = 0.0  # JAAS rad a touching finger closes past its command (TaskEnv; 0: none)
    mapping: str | None = None  # how JAAS maps to the hand: fingertips | slots (TaskEnv; None: the embodiment's)
    # "module:callable" built once per worker as callable(config): an object with begin(trial), __call__(env)
    # (after the reset and every control step), finish(record) -> fields added to the record, close();
    # advdex_eval.demo_recorder records demonstrations with it. ``watch_argument`` is its settings (picklable).
    watch: str | None = None
    watch_argument: Any = None


def worker_main(conn, config: WorkerConfig) -> None:
    """A worker's loop: build the policy, then run the trials it is sent until None or the pipe closes."""
    for signum in PARENT_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, PARENT_SIGNALS)  # blocked since the spawn (_signals_blocked)
    die_with_parent()
    try:
        policy = build_policy(config.policy, config.context)
        if "torch" in sys.modules:
            sys.modules["torch"].set_num_threads(config.threads)
        envs = EnvCache(config, render=getattr(policy, "needs_image", True))
        watcher = build_watcher(config)
        camera = None
        if config.video and config.video_dir is not None:
            from advdex_eval.runner.video import Camera

            camera = Camera(config.video_size)
    except InputError as err:
        conn.send(("fatal", "input", str(err)))
        return
    except Exception:
        conn.send(("fatal", "internal", traceback.format_exc()))
        return
    conn.send(("ready", None, None))
    try:
        while True:
            try:
                trial = conn.recv()
            except EOFError:
                return
            if trial is None:
                return
            conn.send(("result", trial.index, run_one(envs, policy, trial, config, camera, watcher)))
    finally:
        envs.close()
        if watcher is not None:
            watcher.close()
        if camera is not None:
            camera.close()


def _exit_reason(code: int | None) -> str:
    if code is not None and code < 0:
        return f"signal {signal.Signals(-code).name}"
    return f"exit code {code}"


@contextlib.contextmanager
def _signals_blocked():
    """Start a child with the parent's signals blocked: the mask survives fork and exec, so a Ctrl-C while the
    worker imports cannot kill it with a traceback (worker_main ignores them, then unblocks). Blocked rather
    than ignored in the parent too: a signal that arrives during the spawn stays pending and interrupts the
    parent when the mask is restored, where an ignored one would be lost and the run go on to the end."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, PARENT_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class _Worker:
    def __init__(self, context, config: WorkerConfig):
        self.conn, child = context.Pipe()
        self.process = context.Process(target=worker_main, args=(child, config), daemon=True)
        self.process.start()
        child.close()
        self.ready, self.trial, self.since = False, None, time.monotonic()

    def send(self, trial: Trial) -> None:
        self.conn.send(trial)
        self.trial, self.since = trial, time.monotonic()

    def stop(self) -> None:
        """Ask an idle worker to finish; kill a busy one (hung, or its trial abandoned) and one still starting
        (importing torch can take seconds that an interrupted run should not wait for)."""
        if self.ready and self.trial is None and self.process.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(2.0)
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()


def _start_into(pool: list[_Worker], k: int, context, config: WorkerConfig) -> None:
    """Start a worker as ``pool[k]`` (or append it, k = len(pool)) with the signals blocked: one that arrives
    meanwhile interrupts only once the worker is in the pool, whose cleanup then stops it."""
    with _signals_blocked():
        worker = _Worker(context, config)
        pool[k : k + 1] = [worker]


def run_pool(trials: list[Trial], config: WorkerConfig, workers: int, timeout_s: float) -> Iterator[dict]:
    """Run ``trials`` on ``workers`` processes; yields each trial's record as it finishes (any order).

    A policy that does not load is raised as InputError (bad input) or RuntimeError; so is a worker that dies
    or hangs while starting. Closing the generator (or an exception such as KeyboardInterrupt) stops the
    workers, killing those in the middle of a trial. Sets MUJOCO_GL=egl unless it is set, for the workers to
    inherit: they render offscreen whatever the parent's ``__main__`` (re-imported by spawn) imports first."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    context = mp.get_context("spawn")
    pending = deque(trials)
    pool: list[_Worker] = []
    try:
        for _ in range(min(workers, len(trials))):  # in the try: an interrupt while starting stops those started
            _start_into(pool, len(pool), context, config)
        while pending or any(w.trial is not None for w in pool):
            for w in pool:
                if w.ready and w.trial is None and pending:
                    w.send(pending.popleft())
            limits = [
                w.since + (timeout_s if w.ready else STARTUP_TIMEOUT_S)
                for w in pool
                if w.trial is not None or not w.ready
            ]
            wait(
                [w.conn for w in pool] + [w.process.sentinel for w in pool],
                timeout=max(0.0, min(limits) - time.monotonic()) if limits else None,
            )
            for k, w in enumerate(pool):
                record, replace = _check(w, timeout_s)
                if record is not None:
                    yield record
                if replace:
                    w.stop()
                    _start_into(pool, k, context, config)
    finally:
        for w in pool:
            w.stop()


def _check(w: _Worker, timeout_s: float) -> tuple[dict | None, bool]:
    """What happened to one worker: (a finished or failed trial's record, whether to replace the worker)."""
    if w.conn.poll():
        try:
            kind, detail, payload = w.conn.recv()
        except (EOFError, OSError):
            kind = "died"
        if kind == "ready":
            w.ready, w.since = True, time.monotonic()
            return None, False
        if kind == "result":
            w.trial = None
            return payload, False
        if kind == "fatal":
            raise InputError(payload) if detail == "input" else RuntimeError(f"a worker failed to start:\n{payload}")
    elif w.process.is_alive():
        limit = timeout_s if w.ready else STARTUP_TIMEOUT_S
        if (w.ready and w.trial is None) or time.monotonic() - w.since <= limit:
            return None, False
        if not w.ready:
            raise RuntimeError(f"a worker did not start (import and load the policy) within {STARTUP_TIMEOUT_S:.0f} s")
        return error_record(w.trial, f"timed out after {timeout_s:g} s; the worker was killed", timeout_s), True
    w.process.join()
    if not w.ready:
        raise RuntimeError(f"a worker exited while starting ({_exit_reason(w.process.exitcode)})")
    reason = f"the worker crashed ({_exit_reason(w.process.exitcode)})"
    return (error_record(w.trial, reason) if w.trial is not None else None), True


def worker_threads(workers: int) -> int:
    """Torch threads per worker: OMP_NUM_THREADS when set, else the usable cores shared out among the workers
    (docs/conventions.md, "Threads")."""
    return thread_share(workers)
