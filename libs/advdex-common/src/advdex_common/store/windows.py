"""WindowDataset: the (state, image, action chunk) windows every tool trains and evaluates on, and the
episode-level train/validation split."""

from __future__ import annotations

import numpy as np

from advdex_common.errors import InputError
from advdex_common.store.reader import JaasStore, open_store

SPLITS = ("all", "train", "val")


def split_episodes(n_episodes: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Whole-episode split, deterministic in ``seed``: (train, val) sorted episode indices, disjoint, covering
    all episodes; round(E * val_fraction) validation episodes, at least 1 when val_fraction > 0 and E >= 2."""
    if not 0 <= val_fraction < 1:
        raise InputError(f"val_fraction must be in [0, 1), got {val_fraction}")
    n_val = 0 if val_fraction == 0 or n_episodes < 2 else min(n_episodes - 1, max(1, round(n_episodes * val_fraction)))
    order = np.random.default_rng(seed).permutation(n_episodes)
    return np.sort(order[n_val:]), np.sort(order[:n_val])


class WindowDataset:
    """One item per frame t of every episode in the split (a torch Dataset: ``__len__`` / ``__getitem__``).

    Item: ``state`` / ``state_mask`` (108,) = jaas[t]; ``action`` / ``action_mask`` (H, 108) = the actions of
    frames t .. t+H-1 (``JaasStore.actions``: the commands where recorded, else the next states, so jaas[t+1 ..
    t+H]) inside the episode, the last frame's repeated past its end; ``is_pad`` (H,) True from the last frame on
    (no command follows it); ``history`` / ``history_mask`` (K - 1, 108) = jaas[t-K+1 .. t-1], the states before
    frame t, oldest first, the episode's first frame repeated before its start (diffusion_policy's padding of its
    n_obs_steps), for ``history`` = K (1: none, shape (0, 108));
    ``image`` (H, W, 3) uint8 of frame t (if ``images`` and the store has them); ``tactile`` (K,) if present;
    ``instruction``, ``domain``, ``task``; ``episode`` and ``frame`` (t, within the episode).
    Low-dim arrays are held in memory (once per store); each image is read on its own, one chunk.
    """

    def __init__(
        self,
        store: JaasStore | str,
        horizon: int = 16,
        split: str = "all",
        val_fraction: float = 0.1,
        seed: int = 0,
        images: bool = True,
        history: int = 1,
    ):
        if not isinstance(horizon, int | np.integer) or horizon < 1:
            raise InputError(f"horizon must be a positive integer, got {horizon!r}")
        if not isinstance(history, int | np.integer) or history < 1:
            raise InputError(f"history must be a positive integer, got {history!r}")
        if split not in SPLITS:
            raise InputError(f"split must be one of {SPLITS}, got {split!r}")
        self.store = store if isinstance(store, JaasStore) else open_store(store)
        self.horizon, self.history = int(horizon), int(history)
        self.images = images and self.store.has_images
        train, val = split_episodes(self.store.n_episodes, val_fraction, seed)
        self.episodes = {"all": np.arange(self.store.n_episodes), "train": train, "val": val}[split]
        ends = self.store.episode_ends
        self._starts = np.concatenate([[0], ends[:-1]]).astype(np.int64)
        self._lengths = ends - self._starts
        self._offsets = np.concatenate([[0], np.cumsum(self._lengths[self.episodes])]).astype(np.int64)
        self._jaas, self._mask = self.store.load("jaas"), self.store.load("jaas_mask")
        self._action, self._action_mask = self.store.actions()
        self._tactile = self.store.load("tactile") if self.store.has_tactile else None

    def __len__(self) -> int:
        return int(self._offsets[-1])

    def __getitem__(self, i: int) -> dict:
        if not -len(self) <= i < len(self):
            raise IndexError(f"item {i} out of range for {len(self)} windows")
        i %= len(self)
        k = int(np.searchsorted(self._offsets, i, side="right")) - 1
        return self.window(int(self.episodes[k]), int(i - self._offsets[k]))

    def window(self, episode: int, t: int) -> dict:
        """The item for frame ``t`` of ``episode`` (any episode of the store, in this split or not)."""
        if not 0 <= episode < self.store.n_episodes:
            raise IndexError(f"episode {episode} out of range: the store has {self.store.n_episodes}")
        length = int(self._lengths[episode])
        if not 0 <= t < length:
            raise IndexError(f"frame {t} out of range: episode {episode} has {length} frames")
        start = int(self._starts[episode])
        steps = np.arange(t, t + self.horizon)
        rows = start + np.minimum(steps, length - 1)
        past = start + np.maximum(np.arange(t - self.history + 1, t), 0)
        item = {
            "state": self._jaas[start + t],
            "state_mask": self._mask[start + t],
            "history": self._jaas[past],
            "history_mask": self._mask[past],
            "action": self._action[rows],
            "action_mask": self._action_mask[rows],
            "is_pad": steps >= length - 1,
            "instruction": self.store.instructions[episode],
            "domain": self.store.domains[episode],
            "task": self.store.tasks[episode],
            "episode": episode,
            "frame": t,
        }
        if self.images:
            item["image"] = self.store.arrays.image[start + t]
        if self._tactile is not None:
            item["tactile"] = self._tactile[start + t]
        return item
