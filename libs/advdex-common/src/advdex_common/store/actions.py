"""The action of every frame: the commanded one where a store records it (``data/action``), otherwise the next
observed state (docs/store.md, "Actions")."""

from __future__ import annotations

import numpy as np

from advdex_common.store.stats import masked_stats


def next_state_actions(jaas: np.ndarray, mask: np.ndarray, episode_ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(action, action_mask) (N, 108) of a store without commands: frame t's action is frame t + 1's state in the
    same episode, the last frame's is its own state (nothing follows it; windows mark it ``is_pad``)."""
    rows = np.arange(len(jaas)) + 1
    ends = np.asarray(episode_ends, np.int64)
    rows[ends - 1] = ends - 1
    return jaas[rows], mask[rows]


def relative_stats(store, episodes: np.ndarray, horizon: int, max_frames: int, seed: int = 0) -> dict:
    """Masked stats of the chunks' offsets from their state, a[t + k] - s[t] for k < ``horizon`` inside each of
    ``episodes`` (padding left out), over at most ``max_frames`` frames t drawn without replacement (seeded): the
    normalisation of a policy that predicts relative chunks (docs/policy.md, "Relative chunks")."""
    jaas, mask = store.load("jaas"), store.load("jaas_mask")
    action, action_mask = store.actions()
    ends = store.episode_ends
    starts = np.concatenate([[0], ends[:-1]])
    rows = np.concatenate([np.arange(starts[e], ends[e]) for e in episodes])
    if len(rows) > max_frames:
        rows = np.sort(np.random.default_rng(seed).choice(rows, max_frames, replace=False))
    last = ends[np.searchsorted(ends, rows, side="right")] - 1  # the last row of each frame's episode
    future = rows[:, None] + np.arange(horizon)
    valid = future < last[:, None]  # the last frame's action is padding (no command follows it)
    future = np.minimum(future, last[:, None])
    offsets = action[future] - jaas[rows][:, None]
    observed = action_mask[future] & mask[rows][:, None] & valid[..., None]
    return masked_stats(offsets.reshape(-1, jaas.shape[1]), observed.reshape(-1, jaas.shape[1]))


def policy_stats(store, horizon: int, max_frames: int = 8192) -> dict:
    """A policy's normalisation for ``store``: its stats plus the ``relative`` section of its whole episodes'
    chunk offsets (what ``advdex-train`` computes over the training episodes of a mixture)."""
    offsets = relative_stats(store, np.arange(store.n_episodes), horizon, max_frames)
    return {**store.stats, "relative": offsets}
