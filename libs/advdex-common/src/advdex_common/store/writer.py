"""StoreWriter: builds a JAAS store in a temporary sibling, episode by episode, and renames it into place."""

from __future__ import annotations

import json
import math
import weakref
from collections.abc import Iterable
from datetime import UTC, datetime
from importlib.metadata import version

import numpy as np
import zarr

from advdex_common.errors import InputError
from advdex_common.files import exists_error
from advdex_common.jaas import JAAS_DIM, JAAS_VERSION, SLOT_NAMES
from advdex_common.store.episode import Episode, tails_of, validate_episode
from advdex_common.store.integrity import EVERY_CHUNK_WRITTEN
from advdex_common.store.layout import (
    CHECKSUM,
    EPISODE_EMBODIMENT,
    EPISODE_ENDS,
    EPISODE_ORIGIN,
    EPISODE_STRINGS,
    FRAME_FIELDS,
    FRAMES,
    IMAGE_CHUNK_FRAMES,
    IMAGE_CODEC,
    LOWDIM_CHUNK_FRAMES,
    LOWDIM_CODEC,
    META_CHUNK_EPISODES,
    META_CODEC,
    OBJECT_POINTS,
    POINTS_CHUNK_EPISODES,
    STORE_FORMAT,
    STORE_VERSION,
    WRITE_CONFIG,
)
from advdex_common.store.location import Location, build_location, publish
from advdex_common.store.stats import MaskedStats

LOWDIM_BATCH_CHUNKS = 4  # low-dim rows are staged and written 4 chunks at a time
IMAGE_BATCH_BYTES = 64 << 20  # images are staged and written ~64 MiB at a time (zarr encodes chunks in parallel)


class _Appender:
    """Appends rows to zarr arrays that share a chunk length, in lockstep, through reused staging buffers, so
    that every chunk is encoded and written exactly once (a partial chunk only at the very end). ``on_write``
    sees every block of rows written."""

    def __init__(self, arrays: dict[str, zarr.Array], rows: int, on_write=None):
        self.arrays = arrays
        self.buffers = {name: np.empty((rows, *a.shape[1:]), a.dtype) for name, a in arrays.items()}
        self.chunk = next(iter(arrays.values())).chunks[0]
        self.rows, self.filled, self.written = rows, 0, 0
        self.on_write = on_write

    def append(self, blocks: dict[str, np.ndarray]) -> None:
        n, i = len(next(iter(blocks.values()))), 0
        while i < n:
            if self.filled == 0 and n - i >= self.rows:  # big block: write whole chunks straight from it
                k = (n - i) // self.chunk * self.chunk
                self._write({name: b[i : i + k] for name, b in blocks.items()})
                i += k
                continue
            k = min(self.rows - self.filled, n - i)
            for name, block in blocks.items():
                self.buffers[name][self.filled : self.filled + k] = block[i : i + k]
            self.filled, i = self.filled + k, i + k
            if self.filled == self.rows:
                self._write(self.buffers)
                self.filled = 0

    def close(self) -> None:
        if self.filled:
            self._write({name: b[: self.filled] for name, b in self.buffers.items()})
            self.filled = 0

    def _write(self, blocks: dict[str, np.ndarray]) -> None:
        start = self.written
        for name, rows in blocks.items():
            array = self.arrays[name]
            array.resize((start + len(rows), *array.shape[1:]))
            array[start:] = rows
        self.written += len(rows)
        if self.on_write:
            self.on_write(blocks)


class StoreWriter:
    """Writes episodes to a JAAS store at ``url`` (docs/store.md); a context manager.

    Everything goes into a temporary sibling ``.<name>.tmp-<pid>-<random>``. A clean exit computes the masked
    stats of ``data/jaas``, writes the attributes and renames the store into place; an exception (or a writer
    never closed) removes the temporary store, so nothing appears at ``url``. With ``overwrite`` an old store
    is replaced only by that final rename.

    A store of several embodiments (``embodiment`` MIXED, as ``merge_stores`` writes) is declared with
    ``native_dims``, each embodiment's native width (``native`` is padded to the widest); every ``add`` then names
    the episode's embodiment.
    """

    def __init__(
        self,
        url: str,
        *,
        embodiment: str,
        fps: float,
        frame: str = "world",
        provenance: dict | None = None,
        overwrite: bool = False,
        image_chunk_frames: int | None = None,
        native_dims: dict[str, int] | None = None,
    ):
        if not isinstance(embodiment, str) or not embodiment:
            raise InputError(f"embodiment must be a non-empty string, got {embodiment!r}")
        if not isinstance(fps, int | float) or not math.isfinite(fps) or fps <= 0:
            raise InputError(f"fps must be a positive number, got {fps!r}")
        if frame not in FRAMES:
            raise InputError(f"frame must be one of {FRAMES}, got {frame!r}")
        if image_chunk_frames is not None and (not isinstance(image_chunk_frames, int) or image_chunk_frames < 1):
            raise InputError(f"image_chunk_frames must be a positive integer, got {image_chunk_frames!r}")
        provenance = _provenance(provenance)
        self.url = str(url)
        self._target = Location.parse(url)
        if self._target.exists() and not overwrite:
            raise exists_error(self.url)
        self._overwrite = overwrite
        self._image_chunk = image_chunk_frames or IMAGE_CHUNK_FRAMES
        self._attrs = {
            "format": STORE_FORMAT,
            "version": STORE_VERSION,
            "jaas_version": JAAS_VERSION,
            "embodiment": embodiment,
            "fps": float(fps),
            "frame": frame,
            "slot_names": list(SLOT_NAMES),
            "provenance": provenance,
            EVERY_CHUNK_WRITTEN: True,
        }
        self._build = build_location(self._target)
        self._discard = weakref.finalize(self, self._build.remove)
        self._root = zarr.open_group(self._build.zarr_store(read_only=False), mode="w")
        self._tails: dict[str, tuple[int, ...]] = {}
        self._appenders: list[_Appender] = []
        self._stats = MaskedStats(JAAS_DIM)
        self._ends: list[int] = []
        self._labels: dict[str, list[str]] = {key: [] for key in EPISODE_STRINGS}
        self._origins: list[str] = []
        self._object_points: list[np.ndarray] = []
        self._closed = False
        self._episode_embodiments: list[str] | None = None  # only in mixed stores (native_dims)
        if native_dims is not None:
            self._attrs["native_dims"] = native_dims
            self._episode_embodiments = []

    def __enter__(self) -> StoreWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def add(self, episode: Episode, embodiment: str | None = None) -> None:
        """Validate an episode (shapes, dtypes, finite values) and append it along time; ``embodiment`` is the
        episode's in a mixed store (``native_dims``) and only there."""
        if self._closed:
            raise RuntimeError(f"StoreWriter for {self.url} is closed")
        if (embodiment is None) != (self._episode_embodiments is None):
            raise RuntimeError(
                f"StoreWriter for {self.url}: a mixed store (native_dims) takes each episode's "
                "embodiment, another store none"
            )
        arrays = validate_episode(episode, f"{self.url}: episode {len(self._ends)}", self._tails)
        if not self._ends:
            self._tails = tails_of(arrays)
            self._create_arrays(arrays)
        for appender in self._appenders:
            appender.append({name: arrays[name] for name in appender.arrays})
        self._ends.append((self._ends[-1] if self._ends else 0) + len(arrays["jaas"]))
        for key, labels in self._labels.items():
            labels.append(getattr(episode, key))
        self._origins.append(episode.origin)
        if "object_points" in arrays:
            self._object_points.append(arrays["object_points"])
        if embodiment is not None:
            self._episode_embodiments.append(embodiment)

    def close(self) -> str:
        """Finish the store: flush, write meta, stats and attributes, and rename it into place. Returns the url."""
        if self._closed:
            return self.url
        try:
            if not self._ends:
                raise InputError(f"{self.url}: no episodes were added; a store needs at least one")
            for appender in self._appenders:
                appender.close()
            self._write_meta()
            self._root.attrs.update({**self._attrs, "stats": self._stats.result()})
            publish(self._build, self._target, self._overwrite)
        except BaseException:
            self.abort()
            raise
        self._closed = True
        self._discard.detach()
        return self.url

    def add_note(self, text: str) -> None:
        """One line for ``provenance.notes`` (``jaas-map inspect`` shows them): what a converter left out or
        assumed, e.g. shape parameters it could not use. A note already there is not repeated."""
        notes = self._attrs["provenance"].setdefault("notes", [])
        if text not in notes:
            notes.append(text)

    @property
    def mixed(self) -> bool:
        """Whether the store mixes embodiments (``native_dims``): each episode is added with its embodiment."""
        return self._episode_embodiments is not None

    @property
    def notes(self) -> list[str]:
        return list(self._attrs["provenance"].get("notes", []))

    def abort(self) -> None:
        """Drop the temporary store; nothing is written at the url."""
        self._closed = True
        self._discard()

    def _create_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Low-dim arrays share one appender (and feed the stats); images get their own, with smaller chunks."""
        lowdim, images = {}, {}
        for field in (f for f in FRAME_FIELDS if f.name in arrays):
            is_image, tail = field.name == "image", arrays[field.name].shape[1:]
            chunk = self._image_chunk if is_image else LOWDIM_CHUNK_FRAMES
            (images if is_image else lowdim)[field.name] = self._root.create_array(
                field.path,
                shape=(0, *tail),
                dtype=field.dtype,
                chunks=(chunk, *tail),
                compressors=(IMAGE_CODEC if is_image else LOWDIM_CODEC, CHECKSUM),
                config=WRITE_CONFIG,
            )
        rows = LOWDIM_CHUNK_FRAMES * LOWDIM_BATCH_CHUNKS
        self._appenders = [_Appender(lowdim, rows, on_write=lambda b: self._stats.update(b["jaas"], b["jaas_mask"]))]
        if images:
            frame_bytes = math.prod(arrays["image"].shape[1:])
            rows = self._image_chunk * max(1, IMAGE_BATCH_BYTES // (self._image_chunk * frame_bytes))
            self._appenders.append(_Appender(images, rows))

    def _write_meta(self) -> None:
        n_episodes = len(self._ends)
        chunk = min(n_episodes, META_CHUNK_EPISODES)
        meta = dict(chunks=(chunk,), compressors=(META_CODEC, CHECKSUM), config=WRITE_CONFIG)
        ends = self._root.create_array(EPISODE_ENDS, shape=(n_episodes,), dtype=np.int64, **meta)
        ends[:] = np.asarray(self._ends, np.int64)
        labels = {EPISODE_STRINGS[key]: values for key, values in self._labels.items()}
        labels[EPISODE_ORIGIN] = self._origins
        if self._episode_embodiments is not None:
            labels[EPISODE_EMBODIMENT] = self._episode_embodiments
        for path, values in labels.items():
            self._root.create_array(path, shape=(n_episodes,), dtype=str, **meta)[:] = np.array(values)
        if self._object_points:
            points = np.stack(self._object_points)
            self._root.create_array(
                OBJECT_POINTS.path,
                data=points,
                chunks=(min(n_episodes, POINTS_CHUNK_EPISODES), *points.shape[1:]),
                compressors=(META_CODEC, CHECKSUM),
                config=WRITE_CONFIG,
            )


def write_store(url: str, episodes: Iterable[Episode], **writer_kwargs) -> str:
    """Write all ``episodes`` to a new store at ``url`` (keywords as for StoreWriter); returns the url."""
    with StoreWriter(url, **writer_kwargs) as writer:
        for episode in episodes:
            writer.add(episode)
    return writer.url


def _provenance(extra: dict | None) -> dict:
    record = {"tool": "advdex-common", "version": version("advdex-common"), "inputs": [], **(extra or {})}
    record["time"] = datetime.now(UTC).isoformat(timespec="seconds")
    try:
        json.dumps(record)
    except TypeError as err:
        raise InputError(f"provenance must be JSON-serialisable: {err}") from None
    return record
