"""``--policy scripted``: the planner as a Policy (advdex_policy.Policy), with privileged state from the
env (the runner's ``bind_env`` hook)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_eval.planner.grip import grip
from advdex_eval.planner.plans import PLANS
from advdex_eval.planner.skills import Planner
from advdex_eval.planner.wrap import wrap
from advdex_eval.runner.registry import PolicyContext

RIGHT_HAND = jaas.mask_of("right")


class ScriptedPolicy:
    """Plays the task's plan for the bound env: each ``act`` returns the rest of the plan's current block (at
    most one block: the next is planned from the state the hand reached), then holds the last pose."""

    needs_image = False

    def __init__(self, context: PolicyContext, argument: str | None = None):
        missing = [t for t in context.tasks if t not in PLANS]
        if missing:
            raise InputError(f"the scripted planner has no plan for {', '.join(missing)}; it plans {', '.join(PLANS)}")
        self.grip, self.wrap = grip(context.embodiment), wrap(context.embodiment)
        self.rng = np.random.default_rng(context.seed)
        self.env = None

    def reseed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def bind_env(self, env) -> None:
        self.env = env

    def reset(self, task: str, instruction: str) -> None:
        if self.env is None:
            raise RuntimeError("the scripted policy needs the env (bind_env) before reset")
        self.planner = Planner(self.env, self.grip, self.rng, self.wrap)
        self.blocks = PLANS[task](self.planner, self.env.info)
        self.block, self.start = np.empty((0, jaas.HAND_DIM)), 0.0

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]:
        time = float(observation["time"])
        done = round((time - self.start) * self.planner.hz)
        rows = self.block[done:]
        if not len(rows):
            self.block = next(self.blocks, None)
            if self.block is None:  # the plan is over: hold the last pose
                self.block = self.planner.hold(1.0)
            self.start, rows = time, self.block
        chunk = np.zeros((len(rows), jaas.JAAS_DIM), np.float32)
        chunk[:, jaas.hand_slice("right")] = rows
        return chunk, RIGHT_HAND
