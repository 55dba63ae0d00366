"""The JAAS store (docs/store.md): writer, validating reader, window dataset, merge and stats."""

from advdex_common.store.episode import Episode
from advdex_common.store.layout import STORE_FORMAT, STORE_VERSION
from advdex_common.store.merge import merge_stores
from advdex_common.store.reader import JaasStore, StoreArrays, open_store
from advdex_common.store.stats import masked_stats
from advdex_common.store.windows import WindowDataset, split_episodes
from advdex_common.store.writer import StoreWriter, write_store

__all__ = [
    "STORE_FORMAT",
    "STORE_VERSION",
    "Episode",
    "JaasStore",
    "StoreArrays",
    "StoreWriter",
    "WindowDataset",
    "masked_stats",
    "merge_stores",
    "open_store",
    "split_episodes",
    "write_store",
]
