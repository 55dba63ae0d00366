"""``jaas-map export --format diffusion_policy``: a store as a Zarr **v2** replay buffer.

diffusion_policy's ``ReplayBuffer`` runs on zarr 2.x (its environment pins zarr 2.12), which cannot open Zarr
v3; the layout is the same as a JAAS store's (``data/*`` concatenated along time, ``meta/episode_ends``), so the
export rewrites the arrays in format 2 with codecs zarr 2 knows (numcodecs Blosc lz4 and Zstd) and strings as
variable-length UTF-8 object arrays (the ``vlen-utf8`` filter). Names follow diffusion_policy's data sets:
``state`` is the JAAS vector, ``action`` the store's actions (commands, or next states: docs/store.md).
"""

from __future__ import annotations

import numcodecs
import numpy as np
import zarr

from advdex_common.store import JaasStore
from advdex_common.store.layout import IMAGE_CHUNK_FRAMES, LOWDIM_CHUNK_FRAMES
from jaas_map.export.target import built_in_place_of

LOWDIM_COMPRESSOR = numcodecs.Blosc(cname="lz4", clevel=5, shuffle=numcodecs.Blosc.SHUFFLE)
IMAGE_COMPRESSOR = numcodecs.Zstd(level=3)
COPY_FRAMES = 16384  # frames copied at a time: whole low-dim chunks, bounded memory for images
# exported name -> the store's array (None: from store.actions())
DATA_ARRAYS = {
    "state": "jaas",
    "state_mask": "jaas_mask",
    "action": None,
    "action_mask": None,
    "native": "native",
    "image": "image",
    "tactile": "tactile",
    "object_pose": "object_pose",
}


def export_diffusion_policy(store: JaasStore, out: str, overwrite: bool = False) -> str:
    """Write ``store`` as a Zarr v2 replay buffer at ``out`` (a local directory or .zarr.zip); returns ``out``."""
    with built_in_place_of(out, overwrite, zip_ok=True) as build:
        root = zarr.open_group(build.zarr_store(read_only=False), mode="w", zarr_format=2)
        _write_data(root, store)
        _write_meta(root, store)
        root.attrs.update({"exported_from": store.url, "jaas_store": store.attrs})
    return out


def _write_data(root: zarr.Group, store: JaasStore) -> None:
    actions = dict(zip(("action", "action_mask"), store.actions(), strict=True))
    for name, source in DATA_ARRAYS.items():
        array = actions[name] if source is None else getattr(store.arrays, source)
        if array is None:
            continue
        image = name == "image"
        chunk = IMAGE_CHUNK_FRAMES if image else LOWDIM_CHUNK_FRAMES
        written = root.create_array(
            f"data/{name}",
            shape=array.shape,
            dtype=array.dtype,
            chunks=(min(chunk, array.shape[0]), *array.shape[1:]),
            compressors=IMAGE_COMPRESSOR if image else LOWDIM_COMPRESSOR,
        )
        for start in range(0, array.shape[0], COPY_FRAMES):
            written[start : start + COPY_FRAMES] = array[start : start + COPY_FRAMES]


def _write_meta(root: zarr.Group, store: JaasStore) -> None:
    ends = store.episode_ends.astype(np.int64)
    root.create_array("meta/episode_ends", data=ends, chunks=(len(ends),), compressors=LOWDIM_COMPRESSOR)
    labels = {
        "episode_domain": store.domains,
        "episode_task": store.tasks,
        "episode_instruction": store.instructions,
        "episode_origin": store.origins,
    }
    if store.episode_embodiments:
        labels["episode_embodiment"] = store.episode_embodiments
    for name, values in labels.items():
        strings = root.create_array(f"meta/{name}", shape=(len(values),), dtype=str, chunks=(len(values),))
        strings[:] = np.array(values, dtype=object)
    if store.has_object_points:
        points = store.arrays.object_points[:]
        root.create_array("meta/object_points", data=points, chunks=points.shape, compressors=LOWDIM_COMPRESSOR)
