"""The trial plan: which tasks, the first N of each task's protocol, and the shard of it one machine runs."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from advdex_common.errors import InputError


@dataclass(frozen=True)
class Trial:
    """One trial of the plan: ``index`` in the whole (unsharded) plan, ``number`` in its task's protocol."""

    index: int
    number: int
    spec: Any  # advdex_eval.tasks.TrialSpec: task, region, seed, variant


def select_tasks(text: str, tasks: Sequence[str], groups: dict[str, Sequence[str]]) -> list[str]:
    """``a,b`` or a group name (``seen``, ``human``, ``all``) -> task names, in the order given, no repeats."""
    names: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        if part in groups:
            names += groups[part]
        elif part in tasks:
            names.append(part)
        else:
            raise InputError(
                f"unknown task {part!r} in --tasks; expected task names ({', '.join(tasks)}) "
                f"or a group ({', '.join(groups)}), comma-separated"
            )
    return list(dict.fromkeys(names))


def build_plan(tasks: Sequence[str], per_task: int | None, protocol: Callable[[str], Sequence[Any]]) -> list[Trial]:
    """The first ``per_task`` trials (all when None) of ``protocol(task)`` for every task, task after task."""
    plan: list[Trial] = []
    for task in tasks:
        specs = list(protocol(task))
        if per_task is not None and not 1 <= per_task <= len(specs):
            raise InputError(f"--trials must be in 1..{len(specs)} (the protocol of {task}), got {per_task}")
        plan += [Trial(len(plan) + k, k, spec) for k, spec in enumerate(specs[:per_task])]
    return plan


def parse_shard(text: str | None) -> tuple[int, int]:
    """``"I/N"`` -> (I, N) with 0 <= I < N; None -> (0, 1)."""
    if text is None:
        return 0, 1
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise InputError(f"--shard must be I/N (e.g. 0/4), got {text!r}") from None
    if not 0 <= i < n:
        raise InputError(f"--shard {text}: expected 0 <= I < N (shards are numbered from 0)")
    return i, n


def shard(plan: Sequence[Trial], i: int, n: int) -> list[Trial]:
    """Every ``n``-th trial of the plan, starting at ``i``."""
    return list(plan[i::n])
