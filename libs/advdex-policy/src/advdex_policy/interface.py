"""The Policy interface the evaluation tool drives, and CheckpointPolicy, its implementation by a checkpoint."""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_DIM
from advdex_policy.checkpoint import load_checkpoint
from advdex_policy.model import AdvDexPolicy


@runtime_checkable
class Policy(Protocol):
    """``reset`` at the start of every episode; ``act`` once per replanning step.

    The observation holds ``image`` (H, W, 3) uint8, ``state`` (108,) float, ``state_mask`` (108,) bool and
    ``instruction`` str. ``act`` returns the JAAS chunk (H, 108) float32 and its mask, (108,) or (H, 108) bool.
    A policy may also have ``observe(observation)``, which a runner calls with every control step's observation
    (after the reset and after each step), for policies that see the states before the current one.
    """

    def reset(self, task: str, instruction: str) -> None: ...

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]: ...


class CheckpointPolicy:
    """A Policy from a checkpoint directory (or an AdvDexPolicy already loaded).

    ``act`` samples one chunk with a generator reseeded to ``seed`` at every ``reset``, so an episode's
    actions do not depend on the episodes before it; ``reseed(seed)`` (the runner's hook, before every trial)
    changes that seed. The mask is the state's mask within the slots the training stats saw; the chunk is 0
    outside it. ``act_batch`` is the same for B observations in one model call (``act`` is a batch of one).
    A model that sees K > 1 states (``state_history``) takes the K - 1 before the current one from ``observe``:
    ``act`` then needs its observation to be the last one observed (else InputError: the history would be stale).
    """

    def __init__(
        self,
        source: str | os.PathLike | AdvDexPolicy,
        *,
        use_ema: bool = True,
        seed: int = 0,
        device: str | torch.device = "cpu",
        steps: int | None = None,
    ):
        model = source if isinstance(source, AdvDexPolicy) else load_checkpoint(source, use_ema=use_ema)
        self.model = model.to(device).eval()
        self.device = torch.device(device)
        self.seed, self.steps = seed, steps
        self.horizon = model.config.horizon
        self.generator = torch.Generator(device=self.device)
        self.task: str | None = None
        self.instruction: str | None = None
        self.history = model.config.state_history
        self.observed: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.history)

    def reseed(self, seed: int) -> None:
        """Use ``seed`` from now on: the generator is reseeded to it here and at every ``reset``."""
        self.seed = int(seed)
        self.generator.manual_seed(self.seed)

    def reset(self, task: str, instruction: str) -> None:
        self.task, self.instruction = task, instruction
        self.generator.manual_seed(self.seed)
        self.observed.clear()

    def observe(self, observation: Mapping) -> None:
        """Keep the state of one control step's observation (the last ``state_history`` are kept)."""
        if self.history > 1:
            self.observed.append(
                (np.asarray(observation["state"], np.float32), np.asarray(observation["state_mask"], bool))
            )

    def _history(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray] | tuple[None, None]:
        """(1, K - 1, 108) states and masks before ``state``, the episode's first repeated before its start."""
        if self.history == 1:
            return None, None
        if not self.observed or not np.array_equal(self.observed[-1][0], state):
            raise InputError(
                f"this policy sees the {self.history - 1} states before the current one: call observe() with every "
                "control step's observation (the last one observed must be the one acted on)"
            )
        past = list(self.observed)[:-1]
        past = [past[0] if past else self.observed[-1]] * (self.history - 1 - len(past)) + past
        return np.stack([s for s, _ in past])[None], np.stack([m for _, m in past])[None]

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]:
        image = np.asarray(observation["image"])
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[-1] != 3:
            raise InputError(f"observation image must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
        instruction = observation.get("instruction") or self.instruction
        if not isinstance(instruction, str):
            raise InputError("observation has no instruction and reset() was not given one")
        state = np.asarray(observation["state"], np.float32)
        history, history_mask = self._history(state)
        chunks, masks = self.act_batch(
            image[None],
            state[None],
            np.asarray(observation["state_mask"])[None],
            [instruction],
            histories=history,
            history_masks=history_mask,
        )
        return chunks[0], masks[0]

    def act_batch(
        self,
        images: np.ndarray,
        states: np.ndarray,
        state_masks: np.ndarray,
        instructions: list[str],
        noise: np.ndarray | torch.Tensor | None = None,
        histories: np.ndarray | None = None,
        history_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """B observations in one model call: ``images`` (B, H, W, 3) uint8, ``states`` (B, 108) float,
        ``state_masks`` (B, 108) bool, ``instructions`` B strings -> chunks (B, H, 108) float32 and their masks
        (B, 108) bool. ``noise`` (B, H, 108): the sampler's starting noise (e.g. seeded per sample, so results do
        not depend on how samples are batched); by default it is drawn from the policy's generator.
        ``histories`` / ``history_masks`` (B, K - 1, 108): the states before each, for a model that sees K."""
        images = np.asarray(images)
        states = np.asarray(states, np.float32)
        state_masks = np.asarray(state_masks)
        b = len(images)
        if images.dtype != np.uint8 or images.ndim != 4 or images.shape[-1] != 3:
            raise InputError(f"observation images must be (B, H, W, 3) uint8, got {images.shape} {images.dtype}")
        if states.shape != (b, JAAS_DIM) or state_masks.shape != (b, JAAS_DIM) or state_masks.dtype != bool:
            raise InputError(
                f"observation state / state_mask must be ({JAAS_DIM},) float / bool, "
                f"got {states.shape[1:]} / {state_masks.shape[1:]} {state_masks.dtype}"
            )
        if len(instructions) != b or not all(isinstance(s, str) for s in instructions):
            raise InputError(f"expected {b} instruction strings, got {len(instructions)}")
        to = dict(device=self.device)
        mask = torch.from_numpy(state_masks).to(**to)
        if noise is not None:
            noise = torch.as_tensor(noise, dtype=torch.float32).to(**to)
        if histories is not None:
            histories = torch.as_tensor(np.asarray(histories, np.float32)).to(**to)
            history_masks = torch.as_tensor(np.asarray(history_masks, bool)).to(**to)
        chunk = self.model.sample(
            torch.from_numpy(np.ascontiguousarray(images)).to(**to),
            list(instructions),
            torch.from_numpy(states).to(**to),
            mask,
            generator=self.generator,
            steps=self.steps,
            noise=noise,
            history=histories,
            history_mask=history_masks,
        )
        return chunk.cpu().numpy().astype(np.float32), self.model.action_mask(mask, mask).cpu().numpy()
