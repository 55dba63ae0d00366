"""A damaged chunk is refused, never read as zeros or garbage: open_store checks every chunk key, reads decode
through GuardedArray, and JaasStore.verify decodes everything and checks floats are finite."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from advdex_common.errors import InputError
from advdex_common.store import Episode, open_store, write_store
from advdex_common.store.integrity import EVERY_CHUNK_WRITTEN


def small_store(path: Path, *, images: bool = True) -> str:
    rng = np.random.default_rng(0)
    episodes = [
        Episode(
            jaas=rng.standard_normal((n, 108)).astype(np.float32),
            jaas_mask=np.ones((n, 108), bool),
            native=np.zeros((n, 19), np.float32),  # all fill value: still written
            domain="dexh13",
            task="pick",
            instruction="pick",
            image=rng.integers(0, 256, (n, 4, 4, 3), dtype=np.uint8) if images else None,
        )
        for n in (3, 5)
    ]
    return write_store(str(path), episodes, embodiment="dexh13", fps=10, image_chunk_frames=4)


def chunk_file(url: str, array: str, key: str = "c/0/0") -> Path:
    return Path(url) / array / key


@pytest.fixture
def store_url(tmp_path) -> str:
    return small_store(tmp_path / "s.zarr")


def test_every_chunk_is_written_even_all_fill(store_url):
    assert open_store(store_url).attrs[EVERY_CHUNK_WRITTEN] is True
    assert chunk_file(store_url, "data/native").is_file()
    assert (Path(store_url) / "meta/episode_origin/c/0").is_file()  # all "" origins


@pytest.mark.parametrize("array", ["data/jaas", "data/native", "data/jaas_mask"])
def test_missing_chunk_names_store_array_and_chunk(store_url, array):
    chunk_file(store_url, array).unlink()
    with pytest.raises(InputError, match=rf"^{re.escape(store_url)}: {array} chunk c/0/0 \(rows 0-7\) is missing"):
        open_store(store_url)


def test_missing_image_chunk_names_its_rows(store_url):
    chunk_file(store_url, "data/image", "c/1/0/0/0").unlink()
    with pytest.raises(InputError, match=r"data/image chunk c/1/0/0/0 \(rows 4-7\) is missing"):
        open_store(store_url)


def test_missing_meta_chunk(store_url):
    (Path(store_url) / "meta/episode_ends/c/0").unlink()
    with pytest.raises(InputError, match=r"meta/episode_ends chunk c/0 \(rows 0-1\) is missing"):
        open_store(store_url)


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: os.path.getsize(path) // 2])


def flip(path: Path, offset: int = -8) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", [truncate, flip])
def test_undecodable_chunk_is_refused_on_read(store_url, damage):
    damage(chunk_file(store_url, "data/jaas"))
    store = open_store(store_url)  # metadata only
    with pytest.raises(InputError, match=r"data/jaas chunk c/0/0 \(rows 0-7\) cannot be decoded"):
        store.load("jaas")
    with pytest.raises(InputError, match=r"data/jaas chunk c/0/0 .* cannot be decoded"):
        store.verify()


def test_undecodable_image_chunk_is_refused_on_indexed_read(store_url):
    flip(chunk_file(store_url, "data/image", "c/1/0/0/0"))
    store = open_store(store_url)
    assert store.arrays.image[0].shape == (4, 4, 3)  # chunk 0 is intact
    with pytest.raises(InputError, match=r"data/image chunk c/1/0/0/0 \(rows 4-7\) cannot be decoded"):
        store.arrays.image.oindex[[5]]


def test_nan_is_refused_naming_the_first_bad_index(store_url):
    import zarr

    group = zarr.open_group(store_url, mode="a")
    jaas = group["data/jaas"][:]
    jaas[6, 17] = np.nan
    group["data/jaas"][:] = jaas
    store = open_store(store_url)
    with pytest.raises(InputError, match=r"data/jaas has nan at index \(6, 17\); expected finite numbers"):
        store.verify()
    with pytest.raises(InputError, match=r"data/jaas has nan at index \(6, 17\)"):
        store.episode(1)


def test_intact_store_verifies(store_url):
    open_store(store_url).verify()


def test_old_store_without_the_attribute_is_read_as_before(store_url):
    import zarr

    group = zarr.open_group(store_url, mode="a")
    del group.attrs[EVERY_CHUNK_WRITTEN]
    chunk_file(store_url, "data/native").unlink()  # an all-zero chunk zarr used to skip
    assert not open_store(store_url).load("native").any()
