"""The JAAS store layout (docs/store.md): format constants, array paths, dtypes, chunks and codecs.

Every array is chunked along time (or episodes) only. Codecs and chunk sizes were chosen by measurement; see
docs/store.md for the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from zarr.codecs import BloscCodec, Crc32cCodec, ZstdCodec

from advdex_common.jaas import JAAS_DIM

STORE_FORMAT = "jaas-store"
STORE_VERSION = 2  # 2 added data/action + data/action_mask (the commanded actions)
READABLE_VERSIONS = (1, 2)  # a version 1 store reads as one without commanded actions
FRAMES = ("world", "camera")
MIXED = "mixed"  # the embodiment attribute of a store merged from several embodiments

LOWDIM_CHUNK_FRAMES = 16384
IMAGE_CHUNK_FRAMES = 16
META_CHUNK_EPISODES = 65536
POINTS_CHUNK_EPISODES = 256
LOWDIM_CODEC = BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")
IMAGE_CODEC = ZstdCodec(level=3)
META_CODEC = ZstdCodec(level=0)  # zarr's default compressor
# Every chunk carries a crc32c of its compressed bytes, so a flipped or truncated chunk file is refused on read
# rather than decoded into wrong numbers (docs/store.md, "Integrity"); 4 bytes a chunk.
CHECKSUM = Crc32cCodec()
# Every chunk is written, even one that is all fill value (zarr skips those by default): a reader can then tell a
# deleted chunk file from an all-zero chunk (advdex_common.store.integrity).
WRITE_CONFIG = {"write_empty_chunks": True}


@dataclass(frozen=True)
class Field:
    """One array of the store: its path, dtype, trailing shape (None = fixed by the data) and whether every
    store has it. ``per_frame`` arrays have N rows (concatenated episodes), the others E rows."""

    name: str
    path: str
    dtype: type
    tail: tuple[int | None, ...]
    required: bool
    per_frame: bool = True


FRAME_FIELDS = (
    Field("jaas", "data/jaas", np.float32, (JAAS_DIM,), True),
    Field("jaas_mask", "data/jaas_mask", np.bool_, (JAAS_DIM,), True),
    Field("native", "data/native", np.float32, (None,), True),
    Field("image", "data/image", np.uint8, (None, None, 3), False),
    Field("tactile", "data/tactile", np.float32, (None,), False),
    Field("object_pose", "data/object_pose", np.float32, (7,), False),
    Field("action", "data/action", np.float32, (JAAS_DIM,), False),
    Field("action_mask", "data/action_mask", np.bool_, (JAAS_DIM,), False),
)
ACTION_FIELDS = ("action", "action_mask")  # present together, from version 2 on
OBJECT_POINTS = Field("object_points", "meta/object_points", np.float32, (None, 3), False, per_frame=False)
EPISODE_ENDS = "meta/episode_ends"
EPISODE_STRINGS = {
    "domain": "meta/episode_domain",
    "task": "meta/episode_task",
    "instruction": "meta/episode_instruction",
}
# where each episode came from: its input file, or the simulator's initial state ("advdex-eval:task=...,variant=
# ...,region=...,seed=..."), which ``advdex-eval replay`` resets to; from version 2 on
EPISODE_ORIGIN = "meta/episode_origin"
EPISODE_EMBODIMENT = "meta/episode_embodiment"  # only in mixed stores, with the ``native_dims`` attribute
