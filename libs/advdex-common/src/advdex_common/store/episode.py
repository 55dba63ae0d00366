"""The Episode record that is written to and read from a store, and its validation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from advdex_common.errors import InputError
from advdex_common.store.layout import FRAME_FIELDS, OBJECT_POINTS, Field


@dataclass
class Episode:
    """One episode: per-frame arrays of T rows, per-episode labels, and optional arrays (see docs/store.md)."""

    jaas: np.ndarray  # (T, 108) float32
    jaas_mask: np.ndarray  # (T, 108) bool
    native: np.ndarray  # (T, D) float32
    domain: str
    task: str
    instruction: str
    image: np.ndarray | None = None  # (T, H, W, 3) uint8
    tactile: np.ndarray | None = None  # (T, K) float32
    object_points: np.ndarray | None = None  # (P, 3) float32, metres
    object_pose: np.ndarray | None = None  # (T, 7) float32: position + quaternion w-first
    action: np.ndarray | None = None  # (T, 108) float32: the command given at each frame (robots), JAAS
    action_mask: np.ndarray | None = None  # (T, 108) bool, given with ``action``
    origin: str = ""  # where the episode came from (docs/store.md): an input file or a simulator state

    def __len__(self) -> int:
        return len(self.jaas)


def validate_episode(episode: Episode, where: str, tails: dict[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """Check an episode and return its arrays cast to the store dtypes, keyed by field name (absent optional
    arrays left out). ``tails`` maps field name to the trailing shape fixed by the first episode, which also
    fixes which optional arrays every episode has; it is empty while validating the first episode."""
    for key in ("domain", "task", "instruction", "origin"):
        if not isinstance(getattr(episode, key), str):
            raise InputError(f"{where}: {key} must be a string, got {type(getattr(episode, key)).__name__}")
    if not episode.domain:
        raise InputError(f"{where}: domain is empty, expected a label such as 'human_glove' or 'dexh13'")
    jaas = np.asarray(episode.jaas)
    if jaas.ndim != 2 or len(jaas) == 0:
        raise InputError(f"{where}: jaas has shape {jaas.shape}, expected (T, 108) with T >= 1")
    n_frames = len(jaas)
    if (episode.action is None) != (episode.action_mask is None):
        raise InputError(f"{where}: action and action_mask must be given together, got only one of them")
    out = {}
    for field in (*FRAME_FIELDS, OBJECT_POINTS):
        value = getattr(episode, field.name)
        if tails and (value is None) != (field.name not in tails):
            have = "has no" if value is None else "has"
            raise InputError(
                f"{where}: {have} {field.name} but the first episode {'did' if value is None else 'did not'}; "
                "an optional array must be given for every episode or none"
            )
        if value is not None:
            out[field.name] = _check_array(value, field, n_frames if field.per_frame else None, where, tails)
    return out


def tails_of(arrays: dict[str, np.ndarray]) -> dict[str, tuple[int, ...]]:
    """The trailing shapes that the first episode's arrays fix for the later ones."""
    return {name: a.shape if name == OBJECT_POINTS.name else a.shape[1:] for name, a in arrays.items()}


def _check_array(value, field: Field, n_frames: int | None, where: str, tails: dict) -> np.ndarray:
    x = np.asarray(value)
    tail = tails.get(field.name, field.tail)
    expected = ((n_frames,) if n_frames is not None else ()) + tail
    shape_ok = x.ndim == len(expected) and all(e is None or e == g for e, g in zip(expected, x.shape, strict=True))
    if not shape_ok or 0 in x.shape[1:]:
        shown = ", ".join("?" if e is None else str(e) for e in expected)
        raise InputError(f"{where}: {field.name} has shape {x.shape}, expected ({shown})")
    x = _cast(x, field, where)
    if x.dtype.kind == "f" and not np.isfinite(x).all():
        bad = np.flatnonzero(~np.isfinite(x.reshape(len(x), -1)).all(axis=1))[0]
        unit = "frame" if n_frames is not None else "point"
        raise InputError(f"{where}: {field.name} has a NaN or inf at {unit} {bad}, expected finite values")
    return x


def _cast(x: np.ndarray, field: Field, where: str) -> np.ndarray:
    if field.dtype is np.uint8:
        if x.dtype != np.uint8:
            raise InputError(f"{where}: {field.name} has dtype {x.dtype}, expected uint8")
        return x
    if field.dtype is np.bool_:
        if x.dtype != np.bool_ and not (x.dtype.kind in "iu" and np.isin(x, (0, 1)).all()):
            raise InputError(f"{where}: {field.name} has dtype {x.dtype}, expected bool (or integers 0/1)")
        return x.astype(np.bool_, copy=False)
    if x.dtype.kind not in "fiu":
        raise InputError(f"{where}: {field.name} has dtype {x.dtype}, expected float32 (or a real number dtype)")
    return x.astype(np.float32, copy=False)
