"""open_store: open and validate a JAAS store; JaasStore: a thin, lazy view of one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import zarr

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_VERSION, SLOT_NAMES
from advdex_common.store.actions import next_state_actions
from advdex_common.store.episode import Episode
from advdex_common.store.integrity import GuardedArray, guard, verify_array
from advdex_common.store.layout import (
    EPISODE_EMBODIMENT,
    EPISODE_ENDS,
    EPISODE_ORIGIN,
    EPISODE_STRINGS,
    FRAME_FIELDS,
    FRAMES,
    MIXED,
    OBJECT_POINTS,
    READABLE_VERSIONS,
    STORE_FORMAT,
    Field,
)
from advdex_common.store.location import open_group_readonly
from advdex_common.store.stats import STAT_KEYS


@dataclass
class StoreArrays:
    """The store's zarr arrays, read lazily (through GuardedArray: a damaged chunk is an InputError naming it);
    optional ones are None when absent."""

    jaas: GuardedArray
    jaas_mask: GuardedArray
    native: GuardedArray
    image: GuardedArray | None = None
    tactile: GuardedArray | None = None
    object_pose: GuardedArray | None = None
    object_points: GuardedArray | None = None
    action: GuardedArray | None = None
    action_mask: GuardedArray | None = None

    def present(self) -> dict[str, GuardedArray]:
        return {name: array for name, array in vars(self).items() if array is not None}


class JaasStore:
    """An opened, validated store. Arrays stay on disk (``arrays``); only the per-episode meta is in memory."""

    def __init__(self, url: str, group: zarr.Group, arrays: StoreArrays, episode_ends: np.ndarray, labels: dict):
        self.url = url
        self.attrs = dict(group.attrs)
        self.arrays = arrays
        self.episode_ends = episode_ends
        self.domains, self.tasks, self.instructions = labels["domain"], labels["task"], labels["instruction"]
        self.episode_embodiments: list[str] = labels["embodiment"]
        self.origins: list[str] = labels["origin"]  # "" where unknown (version 1 stores)
        self._group = group
        self._loaded: dict[str, np.ndarray] = {}

    embodiment = property(lambda self: self.attrs["embodiment"])
    fps = property(lambda self: self.attrs["fps"])
    frame = property(lambda self: self.attrs["frame"])
    stats = property(lambda self: self.attrs["stats"])
    n_episodes = property(lambda self: len(self.episode_ends))
    n_frames = property(lambda self: int(self.episode_ends[-1]) if len(self.episode_ends) else 0)
    has_images = property(lambda self: self.arrays.image is not None)
    has_tactile = property(lambda self: self.arrays.tactile is not None)
    has_object_points = property(lambda self: self.arrays.object_points is not None)
    has_object_pose = property(lambda self: self.arrays.object_pose is not None)
    has_actions = property(lambda self: self.arrays.action is not None)  # commanded actions recorded

    def __repr__(self) -> str:
        return f"JaasStore({self.url!r}, {self.n_episodes} episodes, {self.n_frames} frames, {self.embodiment})"

    def episode_slice(self, e: int) -> slice:
        """The rows of episode ``e`` in every ``data/*`` array."""
        if not -self.n_episodes <= e < self.n_episodes:
            raise IndexError(f"episode {e} out of range: {self.url} has {self.n_episodes} episodes")
        e %= self.n_episodes
        return slice(int(self.episode_ends[e - 1]) if e else 0, int(self.episode_ends[e]))

    def load(self, name: str) -> np.ndarray:
        """A whole per-frame array (``jaas``, ``jaas_mask``, ``native``, ``tactile``...) in memory, read once."""
        if name not in self._loaded:
            array = getattr(self.arrays, name)
            if array is None:
                raise KeyError(f"{self.url} has no {name} array")
            self._loaded[name] = array[:]
        return self._loaded[name]

    def actions(self) -> tuple[np.ndarray, np.ndarray]:
        """(action, action_mask) (N, 108) of every frame in memory, read once: the recorded commands, or the next
        observed states where the store has none (docs/store.md, "Actions")."""
        if "actions" not in self._loaded:
            if self.has_actions:
                self._loaded["actions"] = (self.load("action"), self.load("action_mask"))
            else:
                jaas, mask = self.load("jaas"), self.load("jaas_mask")
                self._loaded["actions"] = next_state_actions(jaas, mask, self.episode_ends)
        return self._loaded["actions"]

    def episode(self, e: int) -> Episode:
        """Read one episode (only its rows of each array)."""
        rows = self.episode_slice(e)
        a = self.arrays
        native = a.native[rows]
        if self.embodiment == MIXED:
            native = native[:, : self.attrs["native_dims"][self.episode_embodiments[e]]]
        return Episode(
            jaas=a.jaas[rows],
            jaas_mask=a.jaas_mask[rows],
            native=native,
            domain=self.domains[e],
            task=self.tasks[e],
            instruction=self.instructions[e],
            origin=self.origins[e],
            image=a.image[rows] if a.image is not None else None,
            tactile=a.tactile[rows] if a.tactile is not None else None,
            object_points=a.object_points[e] if a.object_points is not None else None,
            object_pose=a.object_pose[rows] if a.object_pose is not None else None,
            action=a.action[rows] if a.action is not None else None,
            action_mask=a.action_mask[rows] if a.action_mask is not None else None,
        )

    def verify(self) -> None:
        """Decode every chunk of every array and check every float is finite (``jaas-map validate``); InputError
        naming the store, the array and the chunk or the first bad index."""
        for array in self.arrays.present().values():
            verify_array(self.url, array)

    def close(self) -> None:
        self._group.store.close()

    def __enter__(self) -> JaasStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_store(url: str) -> JaasStore:
    """Open a store and validate it: format, versions, attributes, every array's shape and dtype, lengths
    against ``meta/episode_ends``. Raises InputError naming the store, the item and expected vs got."""
    url = str(url)
    group = open_group_readonly(url, "store")
    _check_attrs(url, dict(group.attrs))
    ends = _array(url, group, EPISODE_ENDS, np.int64, (None,), required=True)[:]
    if len(ends) and (ends[0] <= 0 or np.any(np.diff(ends) <= 0)):
        raise InputError(f"{url}: {EPISODE_ENDS} must be positive and strictly increasing, got {_preview(ends)}")
    n_frames, n_episodes = (int(ends[-1]) if len(ends) else 0), len(ends)
    arrays = {f.name: _field(url, group, f, n_frames if f.per_frame else n_episodes) for f in FRAME_FIELDS}
    arrays[OBJECT_POINTS.name] = _field(url, group, OBJECT_POINTS, n_episodes)
    if (arrays["action"] is None) != (arrays["action_mask"] is None):
        have, lack = ("data/action", "data/action_mask")[:: 1 if arrays["action_mask"] is None else -1]
        raise InputError(f"{url}: {have} is present but {lack} is missing; they come together")
    labels = {key: _labels(url, group, path, n_episodes, True) for key, path in EPISODE_STRINGS.items()}
    labels["origin"] = _labels(url, group, EPISODE_ORIGIN, n_episodes, False) or [""] * n_episodes
    mixed = group.attrs["embodiment"] == MIXED
    labels["embodiment"] = (
        _labels(url, group, EPISODE_EMBODIMENT, n_episodes, mixed) or [group.attrs["embodiment"]] * n_episodes
    )
    if mixed:
        _check_native_dims(url, group.attrs.get("native_dims"), labels["embodiment"], arrays["native"].shape[1])
    return JaasStore(url, group, StoreArrays(**arrays), ends, labels)


def _check_attrs(url: str, attrs: dict) -> None:
    expected = {"format": STORE_FORMAT, "jaas_version": JAAS_VERSION}
    for key, value in expected.items():
        if attrs.get(key) != value:
            raise InputError(f"{url}: attribute {key} is {attrs.get(key)!r}, expected {value!r}")
    if attrs.get("version") not in READABLE_VERSIONS:
        raise InputError(f"{url}: attribute version is {attrs.get('version')!r}, expected one of {READABLE_VERSIONS}")
    if not isinstance(attrs.get("embodiment"), str) or not attrs["embodiment"]:
        raise InputError(f"{url}: attribute embodiment is {attrs.get('embodiment')!r}, expected a non-empty string")
    fps = attrs.get("fps")
    if not isinstance(fps, int | float) or isinstance(fps, bool) or not fps > 0:
        raise InputError(f"{url}: attribute fps is {fps!r}, expected a positive number")
    if attrs.get("frame") not in FRAMES:
        raise InputError(f"{url}: attribute frame is {attrs.get('frame')!r}, expected one of {FRAMES}")
    if attrs.get("slot_names") != list(SLOT_NAMES):
        raise InputError(f"{url}: attribute slot_names is not the 108 JAAS v{JAAS_VERSION} slot names")
    stats = attrs.get("stats")
    if not isinstance(stats, dict) or any(len(stats.get(k) or ()) != len(SLOT_NAMES) for k in STAT_KEYS):
        raise InputError(f"{url}: attribute stats must hold {', '.join(STAT_KEYS)} lists of 108 values")


def _array(url: str, group: zarr.Group, path: str, dtype, shape: tuple, required: bool) -> GuardedArray | None:
    """The array at ``path`` checked against dtype, shape (None = any length) and, in a store that wrote every
    chunk, its chunks' presence; or None if absent."""
    try:
        array = group[path]
    except KeyError:
        if required:
            raise InputError(f"{url}: {path} is missing") from None
        return None
    except Exception as err:  # unreadable metadata
        raise InputError(f"{url}: {path} cannot be read ({type(err).__name__}: {err})") from None
    if not isinstance(array, zarr.Array):
        raise InputError(f"{url}: {path} is a group, expected an array")
    if len(array.shape) != len(shape) or any(e is not None and e != g for e, g in zip(shape, array.shape, strict=True)):
        shown = ", ".join("any" if e is None else str(e) for e in shape)
        raise InputError(f"{url}: {path} has shape {array.shape}, expected ({shown})")
    if dtype is str:
        if array.dtype.kind not in "TUO":
            raise InputError(f"{url}: {path} has dtype {array.dtype}, expected strings")
    elif array.dtype != np.dtype(dtype):
        raise InputError(f"{url}: {path} has dtype {array.dtype}, expected {np.dtype(dtype)}")
    return guard(url, group, array)


def _field(url: str, group: zarr.Group, field: Field, n_rows: int) -> zarr.Array | None:
    array = _array(url, group, field.path, field.dtype, (n_rows, *field.tail), field.required)
    if array is not None and 0 in array.shape[1:]:
        raise InputError(f"{url}: {field.path} has shape {array.shape}, expected non-empty trailing dimensions")
    return array


def _labels(url: str, group: zarr.Group, path: str, n_episodes: int, required: bool) -> list[str] | None:
    array = _array(url, group, path, str, (n_episodes,), required)
    return None if array is None else [str(s) for s in array[:]]


def _check_native_dims(url: str, dims, embodiments: list[str], width: int) -> None:
    if not isinstance(dims, dict) or any(
        not isinstance(dims.get(e), int) or not 0 < dims[e] <= width for e in set(embodiments)
    ):
        raise InputError(
            f"{url}: attribute native_dims is {dims!r}, expected the native width (<= {width}) of each of "
            f"{sorted(set(embodiments))}"
        )


def _preview(values: np.ndarray) -> str:
    return np.array2string(values[:8]) + (" ..." if len(values) > 8 else "")
