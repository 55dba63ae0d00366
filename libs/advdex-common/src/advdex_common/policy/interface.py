"""The Policy interface the evaluation tool drives, and CheckpointPolicy, its implementation by a checkpoint."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_DIM
from advdex_common.policy.checkpoint import load_checkpoint
from advdex_common.policy.model import AdvDexPolicy


@runtime_checkable
class Policy(Protocol):
    """``reset`` at the start of every episode; ``act`` once per replanning step.

    The observation holds ``image`` (H, W, 3) uint8, ``state`` (108,) float, ``state_mask`` (108,) bool and
    ``instruction`` str. ``act`` returns the JAAS chunk (H, 108) float32 and its mask, (108,) or (H, 108) bool.
    """

    def reset(self, task: str, instruction: str) -> None: ...

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]: ...


class CheckpointPolicy:
    """A Policy from a checkpoint directory (or an AdvDexPolicy already loaded).

    ``act`` samples one chunk with a generator reseeded to ``seed`` at every ``reset``, so an episode's
    actions do not depend on the episodes before it. The mask is the state's mask within the slots the
    training stats saw; the chunk is 0 outside it.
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

    def reset(self, task: str, instruction: str) -> None:
        self.task, self.instruction = task, instruction
        self.generator.manual_seed(self.seed)

    def act(self, observation: Mapping) -> tuple[np.ndarray, np.ndarray]:
        image = np.asarray(observation["image"])
        state = np.asarray(observation["state"], np.float32)
        state_mask = np.asarray(observation["state_mask"])
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[-1] != 3:
            raise InputError(f"observation image must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
        if state.shape != (JAAS_DIM,) or state_mask.shape != (JAAS_DIM,) or state_mask.dtype != bool:
            raise InputError(
                f"observation state / state_mask must be ({JAAS_DIM},) float / bool, "
                f"got {state.shape} / {state_mask.shape} {state_mask.dtype}"
            )
        instruction = observation.get("instruction") or self.instruction
        if not isinstance(instruction, str):
            raise InputError("observation has no instruction and reset() was not given one")
        to = dict(device=self.device)
        mask = torch.from_numpy(state_mask).to(**to)[None]
        chunk = self.model.sample(
            torch.from_numpy(np.ascontiguousarray(image)).to(**to)[None],
            [instruction],
            torch.from_numpy(state).to(**to)[None],
            mask,
            generator=self.generator,
            steps=self.steps,
        )
        return chunk[0].cpu().numpy().astype(np.float32), self.model.action_mask(mask)[0].cpu().numpy()
