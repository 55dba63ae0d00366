"""One ``advdex-eval demos`` run (docs/advdex-eval.md, "Demonstrations"): the episodes through the trial runner
(``run_trial`` in the runner's worker processes, or in this process with ``--workers 0``) with the Recorder as
their watcher, then the kept files published into ``--out`` and ``demos.json`` written.

Episode k of a task has the seed SeedSequence([seed, crc32(task), k % 4, k // 4, DEMO_STREAM]) and the region
k % 4 (protocol-style, but its own stream: demonstrations never replay the evaluation trials of the same seed);
the embodiment and the labels are not in it, so one seed gives the same scenes to every hand. Episodes are tried
in order until N succeed (or ``max_attempts``); the files kept are the first N successes in episode order,
whatever the number of workers. The workers write into the hidden partial run (``demo_journal``), which journals
every finished episode; the kept files are renamed into ``--out`` at the end, so a killed run leaves nothing
half-written there, and ``--resume`` continues it from its journal.
"""

from __future__ import annotations

import json
import os
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from advdex_common.cli import note
from advdex_common.errors import InputError
from advdex_common.files import check_new, write_json
from advdex_common.signals import interrupt_on_signals
from advdex_eval.demo_journal import Journal
from advdex_eval.demo_recorder import DEMO_STREAM, RecordSettings, file_name
from advdex_eval.demos import DOMAINS, VIDEO_DOMAIN, check_request

SUMMARY = "demos.json"
FORMAT, VERSION = "advdex-eval-demos", 1


def episode_spec(task: str, seed: int, k: int, variant: str = "default"):
    """Episode k's TrialSpec: region k % 4, seed from (seed, task, region, k // 4) in the demos' own stream."""
    from advdex_eval.tasks import TrialSpec
    from advdex_eval.tasks.regions import N_REGIONS

    region, config = k % N_REGIONS, k // N_REGIONS
    entropy = [int(seed), zlib.crc32(task.encode()), region, config, DEMO_STREAM]
    return TrialSpec(task, region, int(np.random.SeedSequence(entropy).generate_state(1)[0]), variant)


def kept_prefix(records: dict[int, dict], n: int) -> tuple[int, bool]:
    """(K, enough): the episodes 0..K-1 all finished; ``enough`` when the N-th success is episode K-1."""
    k = successes = 0
    while k in records:
        successes += records[k]["status"] == "success"
        k += 1
        if successes == n:
            return k, True
    return k, False


@dataclass(frozen=True)
class DemoOutcome:
    summary: dict
    files: list[Path]  # the kept demonstrations, in episode order
    complete: bool  # N succeeded
    interrupted: bool


def record_demos(
    *,
    embodiment: str,
    task: str,
    n: int,
    out: Path,
    objects: str = "seen",
    env: str = "default",
    labels: str = "glove",
    seed: int = 0,
    policy: str = "scripted",
    image_size: int = 96,
    control_hz: float = 10.0,
    replan: int = 8,
    workers: int = 1,
    max_attempts: int | None = None,
    perturb: float = 0.0,
    keep_failures: bool = False,
    time_limit_s: float | None = None,
    trial_timeout: float = 600.0,
    overwrite: bool = False,
    resume: bool = False,
    quiet: bool = False,
) -> DemoOutcome:
    """Run the episodes and write the demonstrations into ``out`` (docs/advdex-eval.md, "Demonstrations")."""
    from advdex_eval.runner.local import run_local
    from advdex_eval.runner.perturb import Perturbation
    from advdex_eval.runner.plan import Trial
    from advdex_eval.runner.registry import PolicyContext, resolve_policy, run_mapping
    from advdex_eval.runner.workers import WorkerConfig, run_pool, worker_threads
    from advdex_eval.sim.rates import PHYSICS_HZ

    os.environ.setdefault("MUJOCO_GL", "egl")  # before the task registry imports mujoco (--workers 0 renders here)
    sim, variant, attempts = check_request(embodiment, task, labels, objects, env, n, max_attempts, control_hz)
    if image_size < 8:
        raise InputError(f"--image-size must be at least 8, got {image_size}")
    spec = resolve_policy(policy)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file; expected a directory")
    domain = VIDEO_DOMAIN if labels == "video" else DOMAINS[sim]
    run = {
        "embodiment": embodiment,
        "sim_embodiment": sim,
        "task": task,
        "objects": objects,
        "env": env,
        "variant": variant,
        "labels": labels,
        "domain": domain,
        "policy": spec.label,
        "seed": seed,
        "settings": {
            "control_hz": control_hz,
            "physics_hz": PHYSICS_HZ,
            "image_size": image_size,
            "replan": replan,
            "time_limit_s": time_limit_s,
            "perturb": perturb,
        },
    }
    _check_previous(out, task, attempts, overwrite, resume)
    journal = Journal.open(out, {**run, "keep_failures": keep_failures}, resume, overwrite)
    staging = journal.folder
    settings = RecordSettings(str(staging), labels, domain, keep_failures, seed)
    env_target = "advdex_eval.demo_recorder:video_env" if labels == "video" else WorkerConfig.env_target
    config = WorkerConfig(
        spec,
        PolicyContext(sim, (task,), control_hz, seed),
        embodiment=sim,
        variant=variant,
        image_size=image_size,
        control_hz=control_hz,
        physics_hz=PHYSICS_HZ,
        replan=replan,
        time_limit_s=time_limit_s,
        threads=worker_threads(max(1, workers)),
        perturb=Perturbation(perturb),
        mapping=run_mapping(spec, sim, None),
        env_target=env_target,
        watch="advdex_eval.demo_recorder:Recorder",
        watch_argument=settings,
    )
    records = dict(journal.records)
    resumed = len(records)
    trials = [Trial(k, k, episode_spec(task, seed, k, variant)) for k in range(attempts) if k not in records]
    note(
        f"demos: {n} {task} demonstrations ({embodiment}, {variant}, {labels} labels) by {spec.label}, up to "
        f"{attempts} episodes on {workers or 'no'} worker(s) -> {out}"
        + (f"; {resumed} episodes of the killed run kept (--resume)" if resume else ""),
        quiet=quiet,
    )
    start, interrupted = time.perf_counter(), False
    try:
        with interrupt_on_signals():
            if not kept_prefix(records, n)[1] and trials:
                stream = run_local(trials, config) if workers == 0 else run_pool(trials, config, workers, trial_timeout)
                try:
                    for record in stream:
                        journal.append(record)
                        records[record["index"]] = record
                        _progress(record, records, n, quiet)
                        if kept_prefix(records, n)[1]:
                            break
                finally:
                    stream.close()
        done, complete = kept_prefix(records, n)
    except KeyboardInterrupt:
        interrupted = True
        done, complete = kept_prefix(records, n)
    except BaseException:
        journal.close()  # the finished episodes stay in the partial run, for --resume
        raise
    kept = [records[k] for k in range(done)]
    files = _publish(kept, staging, out, overwrite)
    summary = _summary(run, kept, n, attempts, complete, interrupted, round(time.perf_counter() - start, 2))
    summary["resumed_episodes"] = resumed
    write_json(out / SUMMARY, summary)
    if interrupted:
        journal.close()
    else:
        journal.remove()
    return DemoOutcome(summary, files, complete, interrupted)


def _check_previous(out: Path, task: str, attempts: int, overwrite: bool, resume: bool) -> None:
    """A finished run's summary or files in ``out`` are not replaced silently (a killed run wrote no summary;
    an interrupted one's, ``complete`` false, is what ``--resume`` continues)."""
    if resume and (out / SUMMARY).is_file():
        try:
            finished = json.loads((out / SUMMARY).read_text()).get("complete", False)
        except (OSError, ValueError, AttributeError):
            finished = False
        if finished and not overwrite:
            raise InputError(f"--resume: the run in {out} is complete ({SUMMARY}); nothing to resume")
        return
    check_new(out / SUMMARY, overwrite)
    for k in range(attempts):
        check_new(out / file_name(task, k), overwrite)


def _progress(record: dict, records: dict, n: int, quiet: bool) -> None:
    if quiet:
        return
    status = record["status"]
    what = f"{record.get('frames', '?')} frames" if status == "success" else record.get("reason") or status
    wins = sum(r["status"] == "success" for r in records.values())
    note(f"demos: episode {record['index']} (region {record['region']}): {status}, {what} [{wins}/{n} succeeded]")


def _publish(kept: list[dict], staging: Path, out: Path, overwrite: bool) -> list[Path]:
    """Move the kept episodes' files from the staging directory into ``out`` (renames; a file an interrupted run
    published already is there), and with ``overwrite`` remove the files of the run it replaces that this one
    does not write; returns the demonstrations' paths."""
    moves = [r["file"] for r in kept if r.get("file")]
    pending = [name for name in moves if (staging / name).is_file()]
    for name in pending:
        check_new(out / name, overwrite)
    if overwrite:
        for name in set(_previous_files(out)) - set(moves):
            (out / name).unlink(missing_ok=True)
    for name in pending:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging / name, out / name)
    missing = [name for name in moves if not (out / name).is_file()]
    if missing:
        raise RuntimeError(f"the demonstrations {', '.join(missing[:3])} are in neither {staging} nor {out}")
    return [out / name for name in moves if "/" not in name]


def _previous_files(out: Path) -> list[str]:
    """The files a previous run's demos.json lists (none when it is absent or unreadable)."""
    try:
        previous = json.loads((out / SUMMARY).read_text())
        names = list(previous["files"]) + [f["file"] for f in previous["failures"] if f.get("file")]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return [name for name in names if isinstance(name, str) and ".." not in name and not name.startswith("/")]


def _summary(
    run: dict, kept: list[dict], n: int, attempts: int, complete: bool, interrupted: bool, wall_s: float
) -> dict:
    fields = ("region", "seed", "steps", "time", "frames", "invalid_frames", "wall_s")
    wins = [r for r in kept if r["status"] == "success"]
    failures = [r for r in kept if r["status"] != "success"]
    return {
        "format": FORMAT,
        "version": VERSION,
        **run,
        "n_requested": n,
        "n_success": len(wins),
        "n_failures": len(failures),
        "n_errors": sum(r["status"] == "error" for r in failures),
        "n_episodes": len(kept),
        "max_attempts": attempts,
        "complete": complete,
        "interrupted": interrupted,
        "frames": int(sum(r.get("frames") or 0 for r in wins)),
        "files": [r["file"] for r in wins],
        "episodes": [{"episode": r["index"], "file": r["file"], **{k: r.get(k) for k in fields}} for r in wins],
        "failures": [
            {
                "episode": r["index"],
                "status": r["status"],
                "reason": r["reason"],
                **{k: r.get(k) for k in fields},
                **({"file": r["file"]} if r.get("file") else {}),
            }
            for r in failures
        ],
        "wall_s": wall_s,
    }


def summary_line(summary: dict) -> str:
    s = summary
    return (
        f"demos: {s['n_success']} of {s['n_requested']} {s['task']} demonstrations ({s['embodiment']}, "
        f"{s['labels']} labels) in {s['n_episodes']} episodes, {s['n_failures']} failed "
        f"({s['n_errors']} errors), {s['frames']} frames"
    )
