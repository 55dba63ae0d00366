"""Threads: every process takes its share of the cores (docs/conventions.md)."""

import os

import pytest

from advdex_common import threads


@pytest.mark.parametrize(
    ("omp", "processes", "expected"),
    [(None, 1, 8), (None, 2, 4), (None, 3, 2), (None, 16, 1), ("1", 2, 1), ("3", 1, 3), ("2,1", 2, 4), ("x", 1, 8)],
)
def test_a_process_takes_omp_num_threads_or_its_share_of_the_usable_cores(monkeypatch, omp, processes, expected):
    monkeypatch.setattr(threads, "usable_cores", lambda: 8)
    if omp is None:
        monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    else:
        monkeypatch.setenv("OMP_NUM_THREADS", omp)
    assert threads.thread_share(processes) == expected


def test_the_usable_cores_are_those_of_the_affinity_mask():
    if not hasattr(os, "sched_getaffinity"):
        pytest.skip("no affinity masks on this system")
    assert threads.usable_cores() == len(os.sched_getaffinity(0)) <= (os.cpu_count() or 1)
