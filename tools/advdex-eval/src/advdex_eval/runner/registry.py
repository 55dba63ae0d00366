"""Policies by name: the ``--policy`` registry, the picklable spec a worker builds its policy from, and the
context a policy factory is given.

A ``PolicySpec``'s ``target`` is an import path ``"module:callable"``, called in the worker as
``callable(context, argument)``; nothing is imported here, so the parent process stays light. Register more
policies with ``register_policy`` (the scripted planner: ``register_policy("scripted",
"advdex_eval.planner:ScriptedPolicy", help="the planner, with privileged state")``).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

from advdex_common.errors import InputError


@dataclass(frozen=True)
class PolicyContext:
    """What a policy factory is told about the run."""

    embodiment: str
    tasks: tuple[str, ...]
    control_hz: float
    seed: int


@dataclass(frozen=True)
class PolicySpec:
    """How a worker builds the policy: ``label`` names it in the results."""

    label: str
    target: str
    argument: str | None = None
    mapping: str | None = None  # the JAAS mapping its chunks are in, whatever the run's (None: the run's)


@dataclass(frozen=True)
class PolicyEntry:
    target: str
    argument: str | None  # metavar of the part after "name:", None when the policy takes none
    help: str
    mapping: str | None = None


POLICIES: dict[str, PolicyEntry] = {
    "hold": PolicyEntry("advdex_eval.runner.policies:HoldPolicy", None, "the state repeated: holds still (a baseline)"),
    "random": PolicyEntry("advdex_eval.runner.policies:RandomPolicy", None, "random walks around the state (a floor)"),
    "replay": PolicyEntry("advdex_eval.runner.policies:ReplayPolicy", "STORE", "play back a demonstration of a store"),
    # the planner poses each hand through its slot map (planner.grip), so its chunks mean that map
    "scripted": PolicyEntry(
        "advdex_eval.planner:ScriptedPolicy", None, "the scripted planner, with privileged state", mapping="slots"
    ),
}
CHECKPOINT_TARGET = "advdex_eval.runner.policies:checkpoint_policy"


def register_policy(name: str, target: str, argument: str | None = None, help: str = "") -> None:
    """Make ``--policy name`` (or ``name:ARGUMENT``) build ``target(context, argument)``."""
    POLICIES[name] = PolicyEntry(target, argument, help)


def policy_names() -> list[str]:
    """The accepted ``--policy`` forms, for help and error messages."""
    named = [name if e.argument is None else f"{name}:{e.argument}" for name, e in POLICIES.items()]
    return [*named, "a checkpoint directory", "- (a checkpoint directory on stdin)"]


def resolve_policy(text: str) -> PolicySpec:
    """A ``--policy`` value -> its spec; a directory is a checkpoint. Unknown names list the valid ones."""
    if Path(text).is_dir():
        return PolicySpec(text, CHECKPOINT_TARGET, text)
    name, colon, argument = text.partition(":")
    entry = POLICIES.get(name)
    if entry is None:
        raise InputError(
            f"unknown policy {text!r} (no such name or checkpoint directory); expected {', '.join(policy_names())}"
        )
    if (colon or argument) if entry.argument is None else not argument:
        form = name if entry.argument is None else f"{name}:{entry.argument}"
        raise InputError(f"--policy {text!r}: expected {form}")
    return PolicySpec(text, entry.target, argument or None, entry.mapping)


def run_mapping(spec: PolicySpec, embodiment: str, requested: str | None) -> str:
    """The JAAS mapping a run of ``spec`` on ``embodiment`` executes with: the policy's own where it has one,
    else ``requested``, else the embodiment's default (advdex_retarget.mapping_for)."""
    from advdex_retarget import mapping_for

    if spec.mapping is not None and requested not in (None, spec.mapping):
        raise InputError(f"--finger-map {requested}: the policy {spec.label} plans in the {spec.mapping} finger map")
    return mapping_for(embodiment, spec.mapping or requested)


def build_policy(spec: PolicySpec, context: PolicyContext):
    """Import ``spec.target`` and call it with the context and the argument."""
    module, _, attribute = spec.target.partition(":")
    factory = getattr(importlib.import_module(module), attribute)
    return factory(context, spec.argument)
