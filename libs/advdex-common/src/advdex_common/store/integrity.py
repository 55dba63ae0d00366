"""Chunk integrity of the toolkit's Zarr stores (JAAS and prediction stores).

Zarr reads a missing chunk as the fill value (zeros) and a damaged one as whatever its codec makes of it, so a
deleted or truncated chunk file would pass as data. Stores written by the toolkit therefore write every chunk,
even an all-fill one (``layout.WRITE_CONFIG``), record so in the root attribute ``every_chunk_written``, and
checksum every chunk (``layout.CHECKSUM``, crc32c). Readers check that each array's expected chunk keys are all present
(``check_chunks``) and read through ``GuardedArray``, which turns any decode error into one InputError naming the
store, the array and the chunk. ``verify_array`` decodes every chunk and checks every float is finite
(``jaas-map validate``). Stores written before ``every_chunk_written`` existed may lack all-fill chunks, so only
stores that carry the attribute have their chunk keys checked; ``jaas-map merge OLD --out NEW`` rewrites one."""

from __future__ import annotations

import itertools

import numpy as np
import zarr
from zarr.core.sync import sync

from advdex_common.errors import InputError

EVERY_CHUNK_WRITTEN = "every_chunk_written"  # root attribute: a missing chunk is damage, not an all-fill chunk


def chunk_keys(array: zarr.Array) -> list[str]:
    """The store keys of every chunk of ``array``, in chunk-grid order."""
    grid = itertools.product(*(range(n) for n in array.cdata_shape))
    return [f"{array.path}/{array.metadata.encode_chunk_key(coords)}" for coords in grid]


async def _listed(store, prefix: str) -> set[str]:
    return {key async for key in store.list_prefix(prefix)}


def guard(url: str, group: zarr.Group, array: zarr.Array, *, finite: bool = True) -> GuardedArray:
    """``array`` of the store at ``url`` read through GuardedArray, its chunk keys checked first where the store
    wrote every chunk."""
    if group.attrs.get(EVERY_CHUNK_WRITTEN) is True:
        check_chunks(url, array)
    return GuardedArray(url, array, finite=finite)


def check_chunks(url: str, array: zarr.Array) -> None:
    """InputError naming the first chunk of ``array`` that is not in the store."""
    expected = chunk_keys(array)
    if not expected:
        return
    present = sync(_listed(array.store, f"{array.path}/"))
    for index, key in enumerate(expected):
        if key not in present:
            raise InputError(
                f"{url}: {array.path} chunk {key.removeprefix(array.path + '/')} ({_rows(array, index)}) is "
                f"missing; the store is damaged or incomplete (expected {len(expected)} chunks, found "
                f"{len(present & set(expected))})"
            )


def _rows(array: zarr.Array, index: int) -> str:
    """The first-axis rows of chunk ``index`` (chunks split only the first axis)."""
    per_chunk = array.chunks[0]
    first = (index // int(np.prod(array.cdata_shape[1:], dtype=np.int64))) * per_chunk
    return f"rows {first}-{min(first + per_chunk, array.shape[0]) - 1}"


def _decoded_blocks(url: str, array: zarr.Array):
    """(first index, values) of every chunk of ``array``, decoded; InputError naming the first that does not
    decode."""
    for index, coords in enumerate(itertools.product(*(range(n) for n in array.cdata_shape))):
        try:
            block = np.asarray(array.get_block_selection(coords))
        except Exception as err:
            key = array.metadata.encode_chunk_key(coords)
            raise InputError(
                f"{url}: {array.path} chunk {key} ({_rows(array, index)}) cannot be decoded "
                f"({type(err).__name__}: {err}); the store is damaged"
            ) from None
        yield tuple(c * n for c, n in zip(coords, array.chunks, strict=True)), block


def _undecodable(url: str, array: zarr.Array, err: Exception) -> InputError:
    """The InputError for a read of ``array`` that failed with ``err``: it names the first chunk that does not
    decode (found by decoding each in turn, only on this error path)."""
    try:
        for _ in _decoded_blocks(url, array):
            pass
    except InputError as chunk_error:
        return chunk_error
    return InputError(f"{url}: {array.path} cannot be read ({type(err).__name__}: {err})")


def _first_not_finite(url: str, path: str, values: np.ndarray, offset: tuple[int, ...] = ()) -> InputError | None:
    if values.dtype.kind != "f":
        return None
    bad = ~np.isfinite(values)
    if not bad.any():
        return None
    index = tuple(int(i) for i in np.unravel_index(int(np.argmax(bad)), values.shape))
    if offset:
        index = tuple(i + o for i, o in zip(index, offset, strict=True))
    return InputError(f"{url}: {path} has {values[bad].flat[0]} at index {index}; expected finite numbers")


class GuardedArray:
    """A zarr array whose reads raise one InputError (store, array, chunk) instead of a codec's exception, and
    whose float reads must be finite unless ``finite`` is False (predictions may hold a diverged model's NaN:
    hand-metrics counts those). Everything else (shape, dtype, chunks...) is the array's own."""

    def __init__(self, url: str, array: zarr.Array, *, finite: bool = True):
        self._url, self._array, self._finite = url, array, finite
        self.oindex = _GuardedIndexer(self, array.oindex)

    def __getattr__(self, name: str):
        return getattr(self._array, name)

    def __len__(self) -> int:
        return self._array.shape[0]

    def __getitem__(self, selection) -> np.ndarray:
        return self._read(self._array.__getitem__, selection)

    def _read(self, read, selection) -> np.ndarray:
        try:
            values = read(selection)
        except (IndexError, InputError, KeyboardInterrupt):
            raise
        except Exception as err:
            raise _undecodable(self._url, self._array, err) from None
        if (
            self._finite
            and isinstance(values, np.ndarray)
            and values.dtype.kind == "f"
            and not np.isfinite(values).all()
        ):
            verify_array(self._url, self._array)  # names the first bad index in the whole array
        return values


class _GuardedIndexer:
    def __init__(self, owner: GuardedArray, indexer):
        self._owner, self._indexer = owner, indexer

    def __getitem__(self, selection) -> np.ndarray:
        return self._owner._read(self._indexer.__getitem__, selection)


def verify_array(url: str, array: zarr.Array) -> None:
    """Decode every chunk of ``array``; InputError at the first undecodable chunk or non-finite float."""
    for start, block in _decoded_blocks(url, array):
        error = _first_not_finite(url, array.path, block, start)
        if error is not None:
            raise error
