"""Trials in the calling process, as a worker runs them: the public loop behind ``run_pool``'s workers and the
in-process runs (``demos --workers 0``, tests, benches). ``EnvCache`` keeps one environment, rebuilt when the task
changes; ``run_one`` runs one trial on it (with the video and the watcher of ``WorkerConfig``) and turns an
exception into an error record; ``run_local`` runs a list of trials one after the other, without the workers'
crash or timeout protection."""

from __future__ import annotations

import importlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from advdex_eval.runner.execute import error_record, run_trial
from advdex_eval.runner.plan import Trial
from advdex_eval.runner.registry import build_policy

if TYPE_CHECKING:
    from advdex_eval.runner.workers import WorkerConfig


class EnvCache:
    """The environment trials run in: one at a time, rebuilt when the task changes."""

    def __init__(self, config: WorkerConfig, render: bool):
        module, _, name = config.env_target.partition(":")
        self.factory = getattr(importlib.import_module(module), name)
        self.config, self.render = config, render
        self.task, self.env = None, None

    def get(self, task: str):
        if task != self.task:
            self.close()
            c = self.config
            self.env = self.factory(
                task,
                embodiment=c.embodiment,
                variant=c.variant,
                image_size=c.image_size,
                control_hz=c.control_hz,
                physics_hz=c.physics_hz,
                render=self.render,
                grasp_margin=c.grasp_margin,
                mapping=c.mapping,
            )
            self.task = task
        return self.env

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
        self.task, self.env = None, None


def one_line(err: BaseException) -> str:
    """An exception as the one-line reason of an error record."""
    return f"{type(err).__name__}: {' '.join(str(err).split())}"


class _VideoFrames:
    """One trial's video frames; a rendering failure stops the recording, not the trial."""

    def __init__(self, camera):
        self.camera, self.frames, self.error = camera, [], None

    def __call__(self, env) -> None:
        if self.error is None:
            try:
                self.frames.append(self.camera(env))
            except Exception as err:
                self.error = one_line(err)


def run_one(envs: EnvCache, policy, trial: Trial, config: WorkerConfig, camera=None, watcher=None) -> dict:
    """One trial's record: ``trial`` run on ``envs``' environment for its task, its first ``config.video``
    trials filmed by ``camera`` into ``config.video_dir``, ``watcher`` (``build_watcher``) called as it runs.
    An exception in the trial is an error record (and the environment is rebuilt for the next)."""
    start = time.perf_counter()
    recorder = _VideoFrames(camera) if camera is not None and trial.number < config.video else None
    watch = recorder
    if watcher is not None:
        watcher.begin(trial)
        watch = watcher if recorder is None else (lambda env: (recorder(env), watcher(env)))
    try:
        record = run_trial(
            envs.get(trial.spec.task),
            policy,
            trial,
            replan=config.replan,
            time_limit_s=config.time_limit_s,
            watch=watch,
            perturb=config.perturb,
        )
        if watcher is not None:
            record |= watcher.finish(record)
    except Exception as err:
        envs.close()  # its state is unknown after an exception
        return error_record(trial, one_line(err), round(time.perf_counter() - start, 3))
    if recorder is not None:
        from advdex_eval.runner.video import write_video

        stem = Path(config.video_dir) / f"{trial.spec.task}-{trial.number:02d}-r{trial.spec.region}"
        try:
            if recorder.error:
                raise RuntimeError(recorder.error)
            record["video"] = f"videos/{write_video(recorder.frames, stem, config.control_hz).name}"
        except Exception as err:
            record["video_error"] = recorder.error or one_line(err)
    return record


def build_watcher(config: WorkerConfig):
    """The watcher of ``config.watch``, or None."""
    if config.watch is None:
        return None
    module, _, name = config.watch.partition(":")
    return getattr(importlib.import_module(module), name)(config)


def run_local(trials: list[Trial], config: WorkerConfig) -> Iterator[dict]:
    """The trials' records in this process, one after the other, as a worker runs them (no crash or timeout
    protection: for debugging, tests and the benches)."""
    policy = build_policy(config.policy, config.context)
    envs = EnvCache(config, render=getattr(policy, "needs_image", True))
    watcher = build_watcher(config)
    try:
        for trial in trials:
            yield run_one(envs, policy, trial, config, None, watcher)
    finally:
        envs.close()
        if watcher is not None:
            watcher.close()
