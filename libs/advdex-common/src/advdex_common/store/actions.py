"""The action of every frame: the commanded one where a store records it (``data/action``), otherwise the next
observed state (docs/store.md, "Actions")."""

from __future__ import annotations

import numpy as np


def next_state_actions(jaas: np.ndarray, mask: np.ndarray, episode_ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(action, action_mask) (N, 108) of a store without commands: frame t's action is frame t + 1's state in the
    same episode, the last frame's is its own state (nothing follows it; windows mark it ``is_pad``)."""
    rows = np.arange(len(jaas)) + 1
    ends = np.asarray(episode_ends, np.int64)
    rows[ends - 1] = ends - 1
    return jaas[rows], mask[rows]
