"""Threads: every process takes its share of the cores (docs/conventions.md). torch's default (one intra-op
thread per core in every process) oversubscribes a machine that runs several: on 2 cores, with 2 trial workers or
a training run beside a test suite, a training step went from about 0.2 s to 3.5 s and an inference from 23 ms
to 170-280 ms."""

from __future__ import annotations

import os

OMP_NUM_THREADS = "OMP_NUM_THREADS"


def usable_cores() -> int:
    """The cores this process may run on: its affinity mask (what a Slurm job or a container's cpuset leaves
    it), or all of the machine's where the system has none."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def omp_threads() -> int | None:
    """OMP_NUM_THREADS when it is a whole number >= 1 (a user's or a scheduler's figure per process), else None
    (unset, or a form such as "4,2" that torch would read its own way)."""
    value = os.environ.get(OMP_NUM_THREADS, "").strip()
    return int(value) if value.isdigit() and int(value) >= 1 else None


def core_share(processes: int = 1) -> int:
    """One process's share of the usable cores when ``processes`` share them: cores // processes, at least 1."""
    return max(1, usable_cores() // max(1, processes))


def thread_share(processes: int = 1) -> int:
    """The torch threads of one of ``processes`` processes that share the machine: OMP_NUM_THREADS when set
    (the person or scheduler who set it knows what else runs), else its share of the usable cores."""
    return omp_threads() or core_share(processes)
