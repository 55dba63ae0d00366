"""A policy that sees the states before the current one (state_history = K): the chunk depends on them, the
training batch and CheckpointPolicy feed them the same way, and a policy that was not shown them refuses to act."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tests.policy.test_model import DOMAINS, make_batch, make_stats, randomised, tiny

from advdex_common.errors import InputError
from advdex_policy import AdvDexPolicy, CheckpointPolicy


def model_of(k: int) -> AdvDexPolicy:
    torch.manual_seed(0)
    return randomised(AdvDexPolicy(tiny(state_history=k), make_stats(), DOMAINS)).eval()


def with_history(batch: dict, k: int, seed: int = 3) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {
        **batch,
        "history": torch.randn(len(batch["state"]), k - 1, 108, generator=g),
        "history_mask": batch["state_mask"][:, None].repeat(1, k - 1, 1),
    }


def test_the_chunk_depends_on_the_states_before(tmp_path):
    model, batch = model_of(3), with_history(make_batch(), 3)
    noise = torch.randn(len(batch["state"]), 4, 108, generator=torch.Generator().manual_seed(1))
    args = (batch["image"], batch["instruction"], batch["state"], batch["state_mask"])
    a = model.sample(*args, noise=noise, history=batch["history"], history_mask=batch["history_mask"])
    b = model.sample(*args, noise=noise, history=batch["history"] + 1, history_mask=batch["history_mask"])
    assert not torch.allclose(a, b)
    assert torch.isfinite(model.losses(batch)["loss"])
    with pytest.raises(InputError, match=r"history must be \(B, 2, 108\)"):
        model.sample(*args, noise=noise)


def test_checkpoint_policy_feeds_the_observed_states_oldest_first():
    """Observed states s0, s1, s2 (K = 3): acting on s2 is act_batch with history [s0, s1]; acting right after the
    reset repeats the first state, as the training windows pad an episode's start. Each act follows a reset, so
    both calls draw the same noise from the reseeded generator."""
    policy = CheckpointPolicy(model_of(3), seed=0)
    batch = make_batch(b=4)
    states, mask, image = batch["state"].numpy(), batch["state_mask"].numpy()[0], batch["image"][0].numpy()
    text = "pick up the red ball"
    observation = {"image": image, "state_mask": mask, "instruction": text}

    def explicit(current: int, history: list[int]) -> np.ndarray:
        policy.reset("toy", text)
        chunk, _ = policy.act_batch(
            image[None],
            states[current][None],
            mask[None],
            [text],
            histories=states[history][None],
            history_masks=np.broadcast_to(mask, (1, len(history), 108)),
        )
        return chunk[0]

    def observed(frames: list[int]) -> np.ndarray:
        policy.reset("toy", text)
        for f in frames:
            policy.observe({**observation, "state": states[f]})
        return policy.act({**observation, "state": states[frames[-1]]})[0]

    assert np.array_equal(observed([0, 1, 2]), explicit(2, [0, 1]))
    assert np.array_equal(observed([0]), explicit(0, [0, 0]))
    assert np.array_equal(observed([3, 0, 1, 2]), explicit(2, [0, 1]))  # only the last K are kept
    assert not np.allclose(explicit(2, [0, 1]), explicit(2, [1, 0]))
    policy.reset("toy", text)
    with pytest.raises(InputError, match="call observe"):
        policy.act({**observation, "state": states[0]})  # nothing observed
    policy.observe({**observation, "state": states[0]})
    with pytest.raises(InputError, match="call observe"):
        policy.act({**observation, "state": states[1]})  # not the last observation: the history would be stale
