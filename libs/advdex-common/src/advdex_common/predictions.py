"""The prediction store (docs/advdex-eval.md, "predict"): what ``advdex-eval predict`` writes, ``hand-metrics``
reads.

A Zarr group (a local ``*.zarr`` directory, a ``*.zarr.zip`` file, or any fsspec URL):

======================== ============== ===============================================================
path                     shape, dtype   meaning
======================== ============== ===============================================================
``data/pred``            (M, H, 108) f4 predicted JAAS chunk of each sample; the first chunk is ``pred[m]``
``data/gt``              (M, H, 108) f4 ground-truth JAAS chunk
``data/mask``            (M, H, 108) b  JAAS mask of the ground truth (True = slot observed)
``data/state``           (M, 108) f4    JAAS state the chunk was predicted from
``meta/sample_episode``  (M,) i8        episode of the sample in the source store
``meta/sample_frame``    (M,) i8        frame of the sample in the source store
``meta/object_points``   (M, P, 3) f4   optional: target object's points in the store's frame at the sample's frame
``meta/sample_task``     (M,) str       optional (extension): task name, for per-task breakdowns
``meta/sample_domain``   (M,) str       optional (extension): domain label, for per-domain breakdowns
======================== ============== ===============================================================

Root attributes: ``format = "jaas-predictions"``, ``version = 1``, ``jaas_version = 1`` (a store without it is
read as JAAS v1), ``source_store`` (URI of the JAAS store) and ``checkpoint`` (the checkpoint it came from).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import zarr

from advdex_common.errors import InputError
from advdex_common.files import exists_error
from advdex_common.jaas import JAAS_DIM, JAAS_VERSION
from advdex_common.store.integrity import EVERY_CHUNK_WRITTEN, guard
from advdex_common.store.layout import CHECKSUM, META_CODEC, WRITE_CONFIG
from advdex_common.store.location import Location, build_location, open_group_readonly, publish

FORMAT = "jaas-predictions"
VERSION = 1
_REQUIRED = ("data/pred", "data/gt", "data/mask", "data/state", "meta/sample_episode", "meta/sample_frame")
_STRINGS = ("meta/sample_task", "meta/sample_domain")
_OPTIONAL = ("meta/object_points", *_STRINGS)


@dataclass(frozen=True)
class PredictionStore:
    """A prediction store read into memory and validated."""

    url: str
    pred: np.ndarray
    gt: np.ndarray
    mask: np.ndarray
    state: np.ndarray
    sample_episode: np.ndarray
    sample_frame: np.ndarray
    object_points: np.ndarray | None
    sample_task: np.ndarray | None
    sample_domain: np.ndarray | None
    source_store: str
    checkpoint: str

    def __len__(self) -> int:
        return self.pred.shape[0]

    @property
    def horizon(self) -> int:
        return self.pred.shape[1]


def _validate(arrays: dict[str, np.ndarray | None], where: str) -> None:
    """Check shapes and dtypes of the store's arrays against the contract; raise InputError naming the first
    problem."""
    pred = arrays["data/pred"]
    if pred.ndim != 3 or pred.shape[2] != JAAS_DIM:
        raise InputError(f"{where}: data/pred must have shape (M, H, {JAAS_DIM}), got {pred.shape}")
    m, h, _ = pred.shape
    if m == 0 or h == 0:
        raise InputError(f"{where}: data/pred has shape {pred.shape}: the store holds no predicted sample")
    expected = {
        "data/gt": (m, h, JAAS_DIM),
        "data/mask": (m, h, JAAS_DIM),
        "data/state": (m, JAAS_DIM),
        "meta/sample_episode": (m,),
        "meta/sample_frame": (m,),
        "meta/sample_task": (m,),
        "meta/sample_domain": (m,),
    }
    for name, shape in expected.items():
        got = arrays.get(name)
        if got is not None and got.shape != shape:
            raise InputError(
                f"{where}: {name} must have shape {shape} to match data/pred {pred.shape}, got {got.shape}"
            )
    points = arrays.get("meta/object_points")
    if points is not None and (points.ndim != 3 or points.shape[0] != m or points.shape[2] != 3):
        raise InputError(f"{where}: meta/object_points must have shape ({m}, P, 3), got {points.shape}")
    for name in ("data/pred", "data/gt", "data/state", "meta/object_points"):
        got = arrays.get(name)
        if got is not None and got.dtype.kind != "f":  # (issubdtype raises on numpy's StringDType)
            raise InputError(f"{where}: {name} must be floating point, got {got.dtype}")
    if arrays["data/mask"].dtype.kind != "b":
        raise InputError(f"{where}: data/mask must be bool, got {arrays['data/mask'].dtype}")
    for name in ("meta/sample_episode", "meta/sample_frame"):
        if arrays[name].dtype.kind not in "iu":
            raise InputError(f"{where}: {name} must be integer, got {arrays[name].dtype}")


def write_predictions(
    url: str | os.PathLike,
    *,
    pred: np.ndarray,
    gt: np.ndarray,
    mask: np.ndarray,
    state: np.ndarray,
    sample_episode: np.ndarray,
    sample_frame: np.ndarray,
    object_points: np.ndarray | None = None,
    sample_task: np.ndarray | list[str] | None = None,
    sample_domain: np.ndarray | list[str] | None = None,
    source_store: str,
    checkpoint: str,
    overwrite: bool = False,
) -> str:
    """Write a prediction store atomically (built in a temporary sibling, then renamed into place, as every store
    of the toolkit: ``advdex_common.store.location``); return its URL.

    An existing store is an InputError unless ``overwrite``. Floats are stored as float32, ids as int64.
    """
    url = os.fspath(url).rstrip("/")
    arrays = {
        "data/pred": np.asarray(pred, np.float32),
        "data/gt": np.asarray(gt, np.float32),
        "data/mask": np.asarray(mask),
        "data/state": np.asarray(state, np.float32),
        "meta/sample_episode": np.asarray(sample_episode),
        "meta/sample_frame": np.asarray(sample_frame),
        "meta/object_points": None if object_points is None else np.asarray(object_points, np.float32),
        "meta/sample_task": None if sample_task is None else np.asarray(sample_task, dtype=str),
        "meta/sample_domain": None if sample_domain is None else np.asarray(sample_domain, dtype=str),
    }
    _validate(arrays, url)
    target = Location.parse(url)
    if target.exists() and not overwrite:
        raise exists_error(url)
    build = build_location(target)
    try:
        attributes = dict(
            format=FORMAT,
            version=VERSION,
            jaas_version=JAAS_VERSION,
            source_store=str(source_store),
            checkpoint=str(checkpoint),
            **{EVERY_CHUNK_WRITTEN: True},
        )
        group = zarr.create_group(build.zarr_store(read_only=False), attributes=attributes)
        for key, value in arrays.items():
            if value is None:
                continue
            codecs = dict(compressors=(META_CODEC, CHECKSUM), config=WRITE_CONFIG)
            if value.dtype.kind == "U":
                group.create_array(key, shape=value.shape, dtype=str, **codecs)[:] = value
            else:
                dtype = np.int64 if key in ("meta/sample_episode", "meta/sample_frame") else value.dtype
                group.create_array(key, data=value.astype(dtype, copy=False), **codecs)
        publish(build, target, overwrite)
    finally:
        build.remove()
    return url


def _read(url: str, group: zarr.Group, name: str) -> np.ndarray:
    """The whole array ``name``, its chunks checked and decoded (InputError naming a damaged one). NaN is read as
    it is: hand-metrics counts a diverged model's NaN predictions (exit 3) and refuses NaN in valid ground truth."""
    try:
        array = group[name]
    except Exception as err:  # unreadable metadata: zarr raises several types
        raise InputError(f"{url}: {name} cannot be read ({type(err).__name__}: {err})") from None
    if not isinstance(array, zarr.Array):
        raise InputError(f"{url}: {name} is a group, expected an array")
    return guard(url, group, array, finite=False)[...]


def open_predictions(url: str | os.PathLike) -> PredictionStore:
    """Read and validate a prediction store; InputError names what is wrong (format, version, JAAS version,
    missing array, shape or dtype)."""
    url = os.fspath(url).rstrip("/")
    group = open_group_readonly(url, "prediction store")
    try:
        attrs = dict(group.attrs)
        if attrs.get("format") != FORMAT:
            raise InputError(f"{url}: format is {attrs.get('format')!r}, expected {FORMAT!r} (a prediction store)")
        if attrs.get("version") != VERSION:
            raise InputError(f"{url}: prediction store version {attrs.get('version')!r} is unknown, expected {VERSION}")
        jaas_version = attrs.get("jaas_version", JAAS_VERSION)
        if jaas_version != JAAS_VERSION:
            raise InputError(f"{url}: JAAS version {jaas_version!r} is unknown, expected {JAAS_VERSION}")
        missing = [name for name in _REQUIRED if name not in group]
        if missing:
            raise InputError(f"{url}: missing required array(s) {', '.join(missing)}")
        arrays = {name: _read(url, group, name) for name in _REQUIRED}
        arrays |= {name: _read(url, group, name) if name in group else None for name in _OPTIONAL}
    finally:
        group.store.close()
    _validate(arrays, url)
    strings = {k: None if arrays[k] is None else np.array(arrays[k].tolist(), dtype=str) for k in _STRINGS}
    return PredictionStore(
        url=url,
        pred=arrays["data/pred"],
        gt=arrays["data/gt"],
        mask=arrays["data/mask"],
        state=arrays["data/state"],
        sample_episode=arrays["meta/sample_episode"].astype(np.int64),
        sample_frame=arrays["meta/sample_frame"].astype(np.int64),
        object_points=arrays["meta/object_points"],
        sample_task=strings["meta/sample_task"],
        sample_domain=strings["meta/sample_domain"],
        source_store=str(attrs.get("source_store", "")),
        checkpoint=str(attrs.get("checkpoint", "")),
    )
