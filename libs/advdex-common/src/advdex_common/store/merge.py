"""merge_stores: concatenate JAAS stores of one JAAS version into a new store, stats recomputed."""

from __future__ import annotations

import numpy as np

from advdex_common.errors import InputError
from advdex_common.store.episode import Episode
from advdex_common.store.layout import MIXED
from advdex_common.store.reader import JaasStore, open_store
from advdex_common.store.writer import StoreWriter

_SAME = ("jaas_version", "fps", "frame")
_OPTIONAL = ("has_images", "has_tactile", "has_object_points", "has_object_pose")


def merge_stores(
    urls: list[str], out: str, *, overwrite: bool = False, provenance: dict | None = None, drop_partial: bool = False
) -> str:
    """Concatenate the episodes of ``urls`` into a new store at ``out`` (atomically) and return its url.

    The inputs must agree on JAAS version, fps, frame and which optional arrays they have; with
    ``drop_partial`` an optional array that only some inputs have is left out of the result instead. Commanded
    actions are the exception: when some inputs record them, the others' episodes get their next states as
    actions (what a window reads there anyway), so robot commands survive a merge with human data. The
    result keeps their embodiment when they share one; otherwise it is "mixed": ``data/native`` is zero-padded
    to the widest native vector, ``meta/episode_embodiment`` names each episode's embodiment and the
    ``native_dims`` attribute its native width. Stats are recomputed from the merged data.
    """
    if not urls:
        raise InputError("merge: no input stores given")
    stores = [open_store(url) for url in urls]
    first = stores[0]
    for store in stores[1:]:
        for key in _SAME:
            if store.attrs[key] != first.attrs[key]:
                raise InputError(
                    f"merge: {store.url} has {key}={store.attrs[key]!r} but {first.url} has {first.attrs[key]!r}"
                )
    partial = [flag for flag in _OPTIONAL if len({getattr(store, flag) for store in stores}) > 1]
    if partial and not drop_partial:
        flag = partial[0]
        has = next(store for store in stores if getattr(store, flag))
        lacks = next(store for store in stores if not getattr(store, flag))
        raise InputError(
            f"merge: {has.url} has {flag.removeprefix('has_')} but {lacks.url} lacks it; optional arrays must be in "
            "all inputs or none (pass --drop-partial to leave such arrays out of the merged store)"
        )
    dropped = {flag.removeprefix("has_").replace("images", "image") for flag in partial}
    with_actions = any(store.has_actions for store in stores)
    native_dims = _native_dims(stores)
    embodiment = first.embodiment if len(native_dims) == 1 and first.embodiment != MIXED else MIXED
    width = max(native_dims.values())
    record = {"tool": "jaas-map merge", "inputs": [s.url for s in stores], **(provenance or {})}
    mixed = native_dims if embodiment == MIXED else None
    with StoreWriter(
        out,
        embodiment=embodiment,
        fps=first.fps,
        frame=first.frame,
        provenance=record,
        overwrite=overwrite,
        native_dims=mixed,
    ) as writer:
        for store in stores:
            _copy_episodes(store, writer, width, dropped, with_actions)
    return writer.url


def _native_dims(stores: list[JaasStore]) -> dict[str, int]:
    dims: dict[str, int] = {}
    for store in stores:
        own = (
            store.attrs["native_dims"]
            if store.embodiment == MIXED
            else {store.embodiment: store.arrays.native.shape[1]}
        )
        for name, d in own.items():
            if dims.setdefault(name, d) != d:
                raise InputError(f"merge: {store.url} has native width {d} for {name}, another input has {dims[name]}")
    return dims


def _copy_episodes(store: JaasStore, writer: StoreWriter, width: int, dropped: set[str], with_actions: bool) -> None:
    """Append every episode of ``store`` but its ``dropped`` optional arrays (and its actions, recorded or next
    states, ``with_actions``): low-dim arrays read whole once, images episode by episode."""
    low = {
        name: store.load(name)
        for name in ("jaas", "jaas_mask", "native", "tactile", "object_pose")
        if getattr(store.arrays, name) is not None and name not in dropped
    }
    points = store.arrays.object_points[:] if store.has_object_points and "object_points" not in dropped else None
    images = store.has_images and "image" not in dropped
    action, action_mask = store.actions() if with_actions else (None, None)
    for e in range(store.n_episodes):
        rows = store.episode_slice(e)
        native = low["native"][rows]
        if native.shape[1] < width:
            native = np.pad(native, ((0, 0), (0, width - native.shape[1])))
        writer.add(
            Episode(
                jaas=low["jaas"][rows],
                jaas_mask=low["jaas_mask"][rows],
                native=native,
                domain=store.domains[e],
                task=store.tasks[e],
                instruction=store.instructions[e],
                origin=store.origins[e],
                image=store.arrays.image[rows] if images else None,
                tactile=low["tactile"][rows] if "tactile" in low else None,
                object_points=points[e] if points is not None else None,
                object_pose=low["object_pose"][rows] if "object_pose" in low else None,
                action=action[rows] if with_actions else None,
                action_mask=action_mask[rows] if with_actions else None,
            ),
            store.episode_embodiments[e] if writer.mixed else None,
        )
