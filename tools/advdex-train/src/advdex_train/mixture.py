"""The store mixture: opened and checked stores, the episodes each one contributes (episode-level train / val
split, recipe domain filter), the domain list, the merged normalisation statistics and the discriminator's
inverse-frequency domain weights."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from advdex_common.cli import note
from advdex_common.errors import InputError
from advdex_common.store import WindowDataset, masked_stats, open_store, split_episodes
from advdex_common.store.actions import relative_stats
from advdex_policy import combine_stats, inverse_frequency_weights
from advdex_train.config import MixtureEntry

UNUSED_DOMAIN = "(unused)"  # the second discriminator class of a single-domain mixture
RELATIVE_FRAMES = 8192  # frames per store whose chunks give the relative-chunk stats (x horizon offsets each)


@dataclass
class Source:
    """One store of the mixture: its windows, sampling weight and the episodes it contributes."""

    entry: MixtureEntry
    windows: WindowDataset  # images=False: images are read batch-wise by advdex_train.data
    train: np.ndarray  # episode indices used for training
    val: np.ndarray  # held-out episode indices (probe and validation loss)
    domain_ids: np.ndarray  # (E,) index into Mixture.domains per episode of the store, -1 when unused
    images: np.ndarray | None = None  # the store's decoded images, when the mixture holds them in memory

    def image_rows(self, rows: np.ndarray) -> np.ndarray:
        """The images of store rows ``rows``: from memory when held, else decoded from the store's chunks."""
        if self.images is not None:
            return self.images[rows]
        return self.store.arrays.image.oindex[rows]

    @property
    def store(self):
        return self.windows.store

    def lengths(self, episodes: np.ndarray) -> np.ndarray:
        ends = self.store.episode_ends
        starts = np.concatenate([[0], ends[:-1]])
        return (ends - starts)[episodes]

    def rows(self, episodes: np.ndarray, frames: np.ndarray) -> np.ndarray:
        """Row of frame ``frames`` of ``episodes`` in the store's per-frame arrays."""
        ends = self.store.episode_ends
        return np.where(episodes > 0, ends[np.maximum(episodes - 1, 0)], 0) + frames


@dataclass
class Mixture:
    sources: list[Source]
    domains: list[str]  # sorted; a window's domain label is its index here (domains.json)
    stats: dict  # normalisation statistics of the training episodes (stats.json), combined over the stores, with
    # their chunks' offsets from the state as the "relative" section

    @property
    def weights(self) -> np.ndarray:
        w = np.array([s.entry.weight for s in self.sources])
        return w / w.sum()

    def domain_frequency(self) -> np.ndarray:
        """How often the sampler draws each domain: store weight x share of the store's training episodes."""
        freq = np.zeros(len(self.domains))
        for w, source in zip(self.weights, self.sources, strict=True):
            ids = source.domain_ids[source.train]
            freq += w * np.bincount(ids, minlength=len(self.domains)) / len(ids)
        return freq

    def domain_weights(self) -> torch.Tensor:
        """The discriminator's cross-entropy weights: inverse domain frequency in the mixture, 1 / (K p_d), so
        the expected weight of a drawn window is 1."""
        return inverse_frequency_weights(self.domain_frequency())


def open_mixture(
    entries: list[MixtureEntry],
    *,
    horizon: int,
    val_fraction: float,
    history: int = 1,
    seed: int,
    keep_domain: Callable[[str], bool],
    needs_images: bool,
    image_memory_bytes: int = 0,
    quiet: bool = False,
) -> Mixture:
    """Open and check every store, split episodes (train / val, by whole episodes, seeded) and keep the episodes
    whose domain passes ``keep_domain``. Raises InputError for a missing or bad store, a store of another JAAS
    version, a store without images when the backbone needs them, or a mixture left without training data.

    When the decoded images of every kept store fit in ``image_memory_bytes`` they are read once and held in
    memory: a batch then costs no chunk decoding (which was 3/4 of the loader's time at 48 px)."""
    seen = set()
    for entry in entries:
        if entry.url in seen:
            raise InputError(f"{entry.url}: given twice in the mixture; give each store once with its weight")
        seen.add(entry.url)
    stores = [open_store(entry.url) for entry in entries]
    for store in stores:
        if store.attrs["jaas_version"] != stores[0].attrs["jaas_version"]:
            raise InputError(
                f"{store.url}: JAAS version {store.attrs['jaas_version']}, but {stores[0].url} has "
                f"{stores[0].attrs['jaas_version']}; every store of a mixture needs the same JAAS version"
            )
        if needs_images and not store.has_images:
            raise InputError(f"{store.url}: no data/image, but the policy's image backbone needs one image per frame")
    if len({s.fps for s in stores}) > 1:
        note(
            f"note: the stores' frame rates differ ({sorted({s.fps for s in stores})} fps): a chunk of H frames "
            "spans different durations",
            quiet=quiet,
        )
    kept = []
    for entry, store in zip(entries, stores, strict=True):
        train, val = split_episodes(store.n_episodes, val_fraction, seed)
        use = np.array([keep_domain(d) for d in store.domains], bool)
        train, val = train[use[train]], val[use[val]]
        if len(train) == 0:
            note(f"note: {store.url}: no training episodes of this recipe's domains; left out", quiet=quiet)
            continue
        kept.append((entry, store, train, val))
    if not kept:
        found = sorted({d for s in stores for d in s.domains})
        raise InputError(f"no training episodes: the recipe's domains are not among the stores' domains {found}")
    domains = sorted({s.domains[e] for _, s, train, _ in kept for e in train})
    if len(domains) == 1:  # the discriminator needs two classes; this one is never drawn and weighs 0
        domains.append(UNUSED_DOMAIN)
    index = {d: k for k, d in enumerate(domains)}
    sources = []
    for entry, store, train, val in kept:
        ids = np.array([index.get(d, -1) for d in store.domains], np.int64)
        val = val[ids[val] >= 0]  # a held-out domain never seen in training cannot be labelled
        windows = WindowDataset(store, horizon=horizon, split="all", images=False, history=history)
        sources.append(Source(entry, windows, train, val, ids))
    if needs_images:
        _hold_images(sources, image_memory_bytes, quiet)
    stats = combine_stats([_train_stats(s) for s in sources])
    offsets = [relative_stats(s.store, s.train, horizon, RELATIVE_FRAMES, seed) for s in sources]
    stats["relative"] = combine_stats(offsets)
    return Mixture(sources, domains, stats)


def _hold_images(sources: list[Source], budget: int, quiet: bool) -> None:
    """Read every source's images into memory if all of them fit ``budget`` bytes; else leave them on disk."""
    arrays = [source.store.arrays.image for source in sources]
    total = sum(int(np.prod(a.shape)) * a.dtype.itemsize for a in arrays)
    if total > budget:
        if budget > 0:
            note(
                f"note: the mixture's images take {total / 1e9:.1f} GB, over train.image_memory_gb "
                f"({budget / 1e9:.1f} GB): they are decoded from the stores batch by batch",
                quiet=quiet,
            )
        return
    for source, array in zip(sources, arrays, strict=True):
        source.images = array[:]


def _train_stats(source: Source) -> dict:
    """The store's own stats when every episode trains, else masked stats over the training episodes' frames."""
    store = source.store
    if len(source.train) == store.n_episodes:
        return store.stats
    rows = np.concatenate([np.arange(s.start, s.stop) for s in map(store.episode_slice, source.train.tolist())])
    return masked_stats(store.load("jaas")[rows], store.load("jaas_mask")[rows])
