"""open_store rejects corrupted stores with a message naming the store, the item and expected vs got."""

from __future__ import annotations

import numpy as np
import pytest
import zarr

from advdex_common.errors import InputError
from advdex_common.store import Episode, open_store, write_store


@pytest.fixture
def store_url(tmp_path) -> str:
    rng = np.random.default_rng(0)
    episodes = [
        Episode(
            jaas=rng.standard_normal((n, 108)).astype(np.float32),
            jaas_mask=np.ones((n, 108), bool),
            native=rng.standard_normal((n, 19)).astype(np.float32),
            domain="dexh13",
            task="pick",
            instruction="pick",
            image=rng.integers(0, 256, (n, 4, 4, 3), dtype=np.uint8),
        )
        for n in (3, 5)
    ]
    return write_store(str(tmp_path / "s.zarr"), episodes, embodiment="dexh13", fps=10)


def _replace(group: zarr.Group, path: str, data: np.ndarray) -> None:
    del group[path]
    group.create_array(path, data=data)


def _attr(key, value):
    return lambda g: g.attrs.update({key: value})


CORRUPTIONS = {
    "format": (_attr("format", "zarr"), r"attribute format is 'zarr', expected 'jaas-store'"),
    "version": (_attr("version", 3), r"attribute version is 3, expected one of \(1, 2\)"),
    "jaas_version": (_attr("jaas_version", 9), r"attribute jaas_version is 9, expected 1"),
    "fps": (_attr("fps", -1), r"attribute fps is -1, expected a positive number"),
    "frame": (_attr("frame", "robot"), r"attribute frame is 'robot', expected one of"),
    "slot_names": (_attr("slot_names", ["x"] * 108), r"attribute slot_names is not the 108 JAAS v1 slot names"),
    "stats": (_attr("stats", {}), r"attribute stats must hold mean, std"),
    "missing native": (lambda g: g.__delitem__("data/native"), r"data/native is missing"),
    "short jaas": (lambda g: g["data/jaas"].resize((7, 108)), r"data/jaas has shape \(7, 108\), expected \(8, 108\)"),
    "jaas width": (
        lambda g: _replace(g, "data/jaas", np.zeros((8, 107), np.float32)),
        r"data/jaas has shape \(8, 107\), expected \(8, 108\)",
    ),
    "jaas dtype": (
        lambda g: _replace(g, "data/jaas", np.zeros((8, 108))),
        r"data/jaas has dtype float64, expected float32",
    ),
    "mask shape": (
        lambda g: _replace(g, "data/jaas_mask", np.zeros((9, 108), bool)),
        r"data/jaas_mask has shape \(9, 108\), expected \(8, 108\)",
    ),
    "image length": (
        lambda g: g["data/image"].resize((6, 4, 4, 3)),
        r"data/image has shape \(6, 4, 4, 3\), expected \(8, any, any, 3\)",
    ),
    "image dtype": (
        lambda g: _replace(g, "data/image", np.zeros((8, 4, 4, 3), np.float32)),
        r"data/image has dtype float32, expected uint8",
    ),
    "ends order": (
        lambda g: _replace(g, "meta/episode_ends", np.array([5, 3], np.int64)),
        r"meta/episode_ends must be positive and strictly increasing, got \[5 3\]",
    ),
    "ends zero": (
        lambda g: _replace(g, "meta/episode_ends", np.array([0, 8], np.int64)),
        r"meta/episode_ends must be positive and strictly increasing",
    ),
    "ends dtype": (
        lambda g: _replace(g, "meta/episode_ends", np.array([3, 8], np.int32)),
        r"meta/episode_ends has dtype int32, expected int64",
    ),
    "task length": (
        lambda g: _replace(g, "meta/episode_task", np.array(["pick"], dtype=np.dtypes.StringDType())),
        r"meta/episode_task has shape \(1,\), expected \(2\)",
    ),
    "domain dtype": (
        lambda g: _replace(g, "meta/episode_domain", np.array([1, 2])),
        r"meta/episode_domain has dtype int64, expected strings",
    ),
}


@pytest.mark.parametrize("name", CORRUPTIONS)
def test_corrupted_store_is_rejected(store_url, name):
    corrupt, message = CORRUPTIONS[name]
    corrupt(zarr.open_group(store_url, mode="r+"))
    with pytest.raises(InputError, match=message) as err:
        open_store(store_url)
    assert str(err.value).startswith(f"{store_url}: ") and "\n" not in str(err.value)


def test_missing_path_and_non_store(tmp_path):
    with pytest.raises(InputError, match="no such store"):
        open_store(str(tmp_path / "nope.zarr"))
    (tmp_path / "empty.zarr").mkdir()
    with pytest.raises(InputError, match="not a Zarr group"):
        open_store(str(tmp_path / "empty.zarr"))
    zarr.open_group(str(tmp_path / "plain.zarr"), mode="w")
    with pytest.raises(InputError, match="attribute format is None, expected 'jaas-store'"):
        open_store(str(tmp_path / "plain.zarr"))


def test_valid_store_opens(store_url):
    assert open_store(store_url).n_frames == 8
