"""The built-in policies: hold (the trivial baseline), random (the sanity floor), replay (a store's demonstrations
played back) and checkpoints (the trained model).

A policy is anything with advdex_policy's ``Policy`` interface: ``reset(task, instruction)`` and
``act(observation) -> (chunk (H, 108), mask (108,) or (H, 108))``. The runner also calls two optional hooks when
a policy has them: ``reseed(seed)`` before every trial (a per-trial seed, so a trial's actions do not depend on
the trials before it in the same worker) and ``bind_env(env)`` after every ``env.reset`` (privileged access to
the task's state, for a scripted planner), and ``observe(observation)`` after the reset and every control step
(the states before the current one, for a model with a state history). ``needs_image = False`` lets the runner
skip rendering.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_common.rotations import axis_angle_to_matrix, matrix_to_r6d, r6d_to_matrix
from advdex_common.store.origin import SimOrigin
from advdex_eval.runner.registry import PolicyContext


def checkpoint_policy(context: PolicyContext, path: str):
    """The trained model of a checkpoint directory (advdex_policy.CheckpointPolicy)."""
    from advdex_policy import CheckpointPolicy

    return CheckpointPolicy(path, seed=context.seed)


class HoldPolicy:
    """The trivial baseline: the current state repeated over the chunk (the hand holds still where it is)."""

    horizon = 16
    needs_image = False

    def __init__(self, context: PolicyContext, argument: str | None = None):
        pass

    def reset(self, task: str, instruction: str) -> None:
        pass

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]:
        state = np.asarray(observation["state"], np.float32)
        return np.repeat(state[None], self.horizon, axis=0), np.asarray(observation["state_mask"], bool)


class RandomPolicy:
    """The sanity floor: random walks around the current state in the slots the state's mask holds (wrist
    position 1 cm, wrist rotation 0.05 rad and finger joints 0.1 rad per control step, standard deviations)."""

    horizon = 16
    needs_image = False
    WRIST_STEP, TURN_STEP, JOINT_STEP = 0.01, 0.05, 0.1

    def __init__(self, context: PolicyContext, argument: str | None = None):
        self.rng = np.random.default_rng(context.seed)

    def reseed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self, task: str, instruction: str) -> None:
        pass

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]:
        state = np.asarray(observation["state"], np.float64)
        mask = np.asarray(observation["state_mask"], bool)
        chunk = np.repeat(state[None], self.horizon, axis=0)
        for hand, present in jaas.hands_present(mask).items():
            if not present:
                continue
            h = jaas.hand_slice(hand)
            part = chunk[:, h]
            part[:, jaas.WRIST_T] += self._walk(self.WRIST_STEP, 3)
            part[:, jaas.FINGER_JOINTS] += self._walk(self.JOINT_STEP, 45)
            turns = axis_angle_to_matrix(self.rng.normal(0.0, self.TURN_STEP, (self.horizon, 3)))
            rotation = r6d_to_matrix(state[h][jaas.WRIST_R6D])
            for k in range(self.horizon):
                rotation = turns[k] @ rotation
                part[k, jaas.WRIST_R6D] = matrix_to_r6d(rotation)
            chunk[:, h] = part
        return np.where(mask, chunk, 0.0).astype(np.float32), mask

    def _walk(self, sd: float, width: int) -> np.ndarray:
        return np.cumsum(self.rng.normal(0.0, sd, (self.horizon, width)), axis=0)


class ReplayPolicy:
    """Plays a demonstration of a JAAS store back, open loop: the target of the control step that starts at
    time t is the episode's recorded command at t where the store has commands (docs/store.md, "Actions"),
    else its state at t + dt (dt = 1 / control rate), the last frame's held past the end. The episode is the
    store's episode that starts from the trial's own initial state when the store records one
    (``meta/episode_origin``, as ``advdex-eval replay`` runs it), else one of the store's episodes of the
    trial's task, picked by the trial's seed. Needs a store in the world frame."""

    horizon = 16
    needs_image = False

    def __init__(self, context: PolicyContext, url: str):
        from advdex_common.store import open_store

        self.store = open_store(url)
        if self.store.frame != "world":
            raise InputError(f"{url}: replay needs a store in the world frame, this one is in the {self.store.frame}")
        self.episodes = {t: [e for e, et in enumerate(self.store.tasks) if et == t] for t in context.tasks}
        missing = [t for t, found in self.episodes.items() if not found]
        if missing:
            raise InputError(
                f"{url}: no episode of task {', '.join(missing)} to replay; the store has "
                f"{', '.join(sorted(set(self.store.tasks))) or 'no episodes'}"
            )
        origins = [SimOrigin.parse(text) for text in self.store.origins]
        self.by_origin = {origin: e for e, origin in enumerate(origins) if origin is not None}
        self.dt = 1.0 / context.control_hz
        self.rng = np.random.default_rng(context.seed)
        self.own: int | None = None  # the episode of the trial's initial state, set by bind_env
        self.action = self.mask = None

    def reseed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def bind_env(self, env) -> None:
        spec = env.spec
        self.own = self.by_origin.get(SimOrigin(spec.task, spec.variant, int(spec.region), int(spec.seed)))

    def reset(self, task: str, instruction: str) -> None:
        choices = self.episodes[task]
        episode = self.own if self.own is not None else choices[int(self.rng.integers(len(choices)))]
        rows = self.store.episode_slice(episode)
        if self.store.has_actions:
            action, mask = self.store.actions()
        else:
            action, mask = self.store.load("jaas"), self.store.load("jaas_mask")
        self.action, self.mask = action[rows], mask[rows]

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]:
        ahead = 0 if self.store.has_actions else 1  # a command is given at t; a state is reached at t + dt
        times = float(observation["time"]) + self.dt * np.arange(ahead, ahead + self.horizon)
        frames = np.clip(np.rint(times * self.store.fps).astype(int), 0, len(self.action) - 1)
        return self.action[frames].astype(np.float32), self.mask[frames]
