"""Simulated evaluation tasks of the paper: the five seen tasks of Table 2, the four human-only tasks of Table 3,
their object / environment variants, and the 20-trial protocol (docs/tasks.md)."""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from advdex_common.errors import InputError
from advdex_eval.tasks.box_doll import BoxDoll
from advdex_eval.tasks.grasp_multi import GraspMulti
from advdex_eval.tasks.grasp_single import GraspSingle
from advdex_eval.tasks.move_bottle import MoveBottle
from advdex_eval.tasks.pour_water import PourWater
from advdex_eval.tasks.press_button import PressButton
from advdex_eval.tasks.push_cube import PushCube
from advdex_eval.tasks.regions import N_REGIONS
from advdex_eval.tasks.scene import VARIANTS
from advdex_eval.tasks.stack_bottle import StackBottle
from advdex_eval.tasks.task import Task
from advdex_eval.tasks.tool_use import ToolUse

TASKS: dict[str, Task] = {
    task.name: task
    for task in (
        GraspSingle(),
        GraspMulti(),
        PourWater(),
        PushCube(),
        StackBottle(),
        BoxDoll(),
        PressButton(),
        MoveBottle(),
        ToolUse(),
    )
}
SEEN_TASKS = ("grasp_single", "grasp_multi", "pour_water", "push_cube", "stack_bottle")
HUMAN_ONLY_TASKS = ("box_doll", "press_button", "move_bottle", "tool_use")
CONFIGURATIONS = 5  # seeded initial configurations per region


def get_task(name: str) -> Task:
    """The task registered under ``name``; an unknown name is an InputError listing the valid ones."""
    try:
        return TASKS[name]
    except KeyError:
        raise InputError(f"unknown task {name!r}; expected one of {', '.join(TASKS)}") from None


@dataclass(frozen=True)
class TrialSpec:
    """One trial: the task, the workspace region (0..3) of its object, the seed of its initial configuration
    (objects drawn by build, poses by reset) and the variant."""

    task: str
    region: int
    seed: int
    variant: str = "default"


def protocol(task: str, seed: int = 0, variant: str = "default") -> list[TrialSpec]:
    """The task's 20 trials: 4 regions x 5 configurations, region-major. Trial seeds come from
    SeedSequence((seed, crc32(task), region, k)), so the same (seed, task) gives the same trials in every variant."""
    get_task(task).check_variant(variant)
    code = zlib.crc32(task.encode())
    return [
        TrialSpec(task, region, int(np.random.SeedSequence([seed, code, region, k]).generate_state(1)[0]), variant)
        for region in range(N_REGIONS)
        for k in range(CONFIGURATIONS)
    ]


__all__ = [
    "HUMAN_ONLY_TASKS",
    "SEEN_TASKS",
    "TASKS",
    "VARIANTS",
    "Task",
    "TrialSpec",
    "get_task",
    "protocol",
]
