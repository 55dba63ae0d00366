"""One evaluation: a plan's trials through the workers into a results directory, with progress on stderr and a
summary at the end. Ctrl-C (or SIGTERM, as a scheduler sends before it kills a job) stops the workers and
writes the trials that finished, marked interrupted."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from advdex_common.cli import progress
from advdex_common.signals import interrupt_on_signals
from advdex_eval.runner.local import run_local
from advdex_eval.runner.plan import Trial
from advdex_eval.runner.results import ResultsDir, summarize
from advdex_eval.runner.workers import WorkerConfig, run_pool


@dataclass(frozen=True)
class Outcome:
    summary: dict
    path: Path  # summary.json
    interrupted: bool


def evaluate(
    trials: list[Trial],
    run: dict,
    tasks: list[str],
    config: WorkerConfig,
    out: Path,
    *,
    workers: int,
    timeout_s: float,
    plan_size: int,
    shard: str | None = None,
    overwrite: bool = False,
    quiet: bool = False,
) -> Outcome:
    """Run ``trials`` (a plan, or one shard of a plan of ``plan_size``) and write ``out``: trials.jsonl,
    summary.json and, when ``config.video``, videos/. ``run`` holds the summary's run fields (policy, seed,
    embodiment, variant, trials_per_task, settings)."""
    results = ResultsDir(out, overwrite, videos=config.video > 0)
    config = replace(config, video_dir=str(results.video_dir) if results.video_dir else None)
    start, interrupted = time.perf_counter(), False
    try:
        with interrupt_on_signals():
            # workers 0: in this process, as `demos --workers 0` (no crash or timeout protection)
            records = run_local(trials, config) if workers == 0 else run_pool(trials, config, workers, timeout_s)
            try:
                for _ in progress(trials, "trials", quiet=quiet):
                    results.add(next(records))
            finally:
                records.close()
    except KeyboardInterrupt:
        interrupted = True
    except BaseException:
        results.discard()
        raise
    summary = summarize(
        results.records,
        run,
        tasks,
        n_planned=len(trials),
        plan_size=plan_size,
        shard=shard,
        interrupted=interrupted,
        wall_s=round(time.perf_counter() - start, 2),
    )
    return Outcome(summary, results.finish(summary), interrupted)
