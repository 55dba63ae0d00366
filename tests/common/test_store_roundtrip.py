"""StoreWriter / open_store round trips, URL forms, atomicity and add() validation."""

from __future__ import annotations

import gc
import json
import os

import fsspec
import numpy as np
import pytest

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_VERSION, SLOT_NAMES
from advdex_common.store import STORE_VERSION, Episode, StoreWriter, masked_stats, open_store, write_store


def make_episode(rng, n, *, d=19, image=(8, 6), tactile=None, points=None, pose=False, task="pick"):
    return Episode(
        jaas=rng.standard_normal((n, 108)).astype(np.float32),
        jaas_mask=rng.random((n, 108)) < 0.6,
        native=rng.standard_normal((n, d)).astype(np.float32),
        domain="dexh13",
        task=task,
        instruction=f"{task} the cup",
        image=rng.integers(0, 256, (n, *image, 3), dtype=np.uint8) if image else None,
        tactile=rng.random((n, tactile), dtype=np.float32) if tactile else None,
        object_points=rng.standard_normal((points, 3)).astype(np.float32) if points else None,
        object_pose=rng.standard_normal((n, 7)).astype(np.float32) if pose else None,
    )


def assert_same_episode(got: Episode, want: Episode) -> None:
    for key in ("jaas", "jaas_mask", "native", "image", "tactile", "object_points", "object_pose"):
        a, b = getattr(got, key), getattr(want, key)
        assert (a is None) == (b is None), key
        if b is not None:
            np.testing.assert_array_equal(a, b, err_msg=key)
            assert a.dtype == b.dtype, key
    assert (got.domain, got.task, got.instruction) == (want.domain, want.task, want.instruction)


def leftovers(folder) -> list[str]:
    return sorted(name for name in os.listdir(folder) if name.startswith("."))


def test_round_trip_with_every_optional_array(tmp_path):
    rng = np.random.default_rng(0)
    episodes = [make_episode(rng, n, tactile=4, points=32, pose=True, task=f"t{i}") for i, n in enumerate((7, 1, 40))]
    url = write_store(
        str(tmp_path / "a.zarr"),
        episodes,
        embodiment="dexh13",
        fps=15,
        frame="camera",
        provenance={"tool": "jaas-map", "inputs": ["x.npz"]},
        image_chunk_frames=4,
    )
    store = open_store(url)
    assert (store.n_episodes, store.n_frames) == (3, 48)
    np.testing.assert_array_equal(store.episode_ends, [7, 8, 48])
    assert store.episode_ends.dtype == np.int64
    assert store.episode_slice(2) == slice(8, 48)
    assert (store.embodiment, store.fps, store.frame) == ("dexh13", 15.0, "camera")
    assert store.tasks == ["t0", "t1", "t2"] and store.domains == ["dexh13"] * 3
    assert store.has_images and store.has_tactile and store.has_object_points and store.has_object_pose
    assert store.arrays.image.chunks == (4, 8, 6, 3)
    attrs = store.attrs
    assert attrs["format"] == "jaas-store" and attrs["version"] == STORE_VERSION
    assert attrs["jaas_version"] == JAAS_VERSION and attrs["slot_names"] == list(SLOT_NAMES)
    assert attrs["provenance"]["tool"] == "jaas-map" and attrs["provenance"]["inputs"] == ["x.npz"]
    assert "time" in attrs["provenance"] and "version" in attrs["provenance"]
    for e, episode in enumerate(episodes):
        assert_same_episode(store.episode(e), episode)
    jaas = np.concatenate([e.jaas for e in episodes])
    mask = np.concatenate([e.jaas_mask for e in episodes])
    assert store.stats == json.loads(json.dumps(masked_stats(jaas, mask)))


def test_minimal_store_and_dtype_casting(tmp_path):
    rng = np.random.default_rng(1)
    episode = make_episode(rng, 5, image=None)
    episode.jaas = episode.jaas.astype(np.float64)
    episode.jaas_mask = episode.jaas_mask.astype(np.int64)
    store = open_store(write_store(str(tmp_path / "a.zarr"), [episode], embodiment="mano", fps=30))
    assert not (store.has_images or store.has_tactile or store.has_object_points or store.has_object_pose)
    assert store.arrays.jaas.dtype == np.float32 and store.arrays.jaas_mask.dtype == bool
    np.testing.assert_array_equal(store.episode(0).jaas, episode.jaas.astype(np.float32))


def test_many_small_episodes_span_several_chunks(tmp_path):
    rng = np.random.default_rng(2)
    episodes = [make_episode(rng, int(n), image=(4, 4)) for n in rng.integers(1, 400, 120)]
    store = open_store(write_store(str(tmp_path / "a.zarr"), episodes, embodiment="mano", fps=30))
    assert store.n_frames == sum(len(e) for e in episodes) > 16384  # more than one low-dim chunk
    for e in (0, 57, 119):
        assert_same_episode(store.episode(e), episodes[e])


@pytest.mark.parametrize("form", ["file", "zip", "memory"])
def test_url_forms(tmp_path, form):
    url = {"file": f"file://{tmp_path}/a.zarr", "zip": str(tmp_path / "a.zarr.zip"), "memory": "memory://t/a.zarr"}[
        form
    ]
    rng = np.random.default_rng(3)
    episodes = [make_episode(rng, n, points=5) for n in (3, 9)]
    try:
        assert write_store(url, episodes, embodiment="dexh13", fps=10) == url
        with open_store(url) as store:
            assert store.n_episodes == 2
            assert_same_episode(store.episode(1), episodes[1])
        with pytest.raises(InputError, match="exists; pass --overwrite"):
            write_store(url, episodes, embodiment="dexh13", fps=10)
        write_store(url, episodes[:1], embodiment="dexh13", fps=10, overwrite=True)
        assert open_store(url).n_episodes == 1
    finally:
        fsspec.filesystem("memory").rm("/t", recursive=True) if form == "memory" else None
    if form != "memory":
        assert leftovers(tmp_path) == []


def test_memory_store_leaves_no_temporary_keys():
    rng = np.random.default_rng(4)
    fs = fsspec.filesystem("memory")
    try:
        write_store("memory://m/a.zarr", [make_episode(rng, 4)], embodiment="dexh13", fps=10)
        with pytest.raises(RuntimeError), StoreWriter("memory://m/b.zarr", embodiment="dexh13", fps=10) as writer:
            writer.add(make_episode(rng, 4))
            raise RuntimeError("boom")
        assert sorted(p.rsplit("/", 1)[-1] for p in fs.ls("/m", detail=False)) == ["a.zarr"]
    finally:
        fs.rm("/m", recursive=True)


@pytest.mark.parametrize("name", ["a.zarr", "a.zarr.zip"])
def test_exception_inside_with_leaves_nothing_and_keeps_the_old_store(tmp_path, name):
    rng = np.random.default_rng(5)
    url = str(tmp_path / name)
    with pytest.raises(RuntimeError), StoreWriter(url, embodiment="dexh13", fps=10) as writer:
        writer.add(make_episode(rng, 4))
        raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []
    old = [make_episode(rng, 6), make_episode(rng, 2)]
    write_store(url, old, embodiment="dexh13", fps=10)
    with pytest.raises(RuntimeError), StoreWriter(url, embodiment="dexh13", fps=10, overwrite=True) as writer:
        writer.add(make_episode(rng, 3))
        raise RuntimeError("boom")
    store = open_store(url)
    assert store.n_episodes == 2
    assert_same_episode(store.episode(0), old[0])
    assert leftovers(tmp_path) == []


def test_writer_never_closed_removes_its_temporary(tmp_path):
    writer = StoreWriter(str(tmp_path / "a.zarr"), embodiment="dexh13", fps=10)
    writer.add(make_episode(np.random.default_rng(6), 3))
    assert leftovers(tmp_path) != []
    del writer
    gc.collect()
    assert os.listdir(tmp_path) == []


def test_no_episodes_is_an_error_and_writes_nothing(tmp_path):
    with pytest.raises(InputError, match="no episodes"):
        write_store(str(tmp_path / "a.zarr"), [], embodiment="dexh13", fps=10)
    assert os.listdir(tmp_path) == []


def test_bad_writer_arguments(tmp_path):
    url = str(tmp_path / "a.zarr")
    with pytest.raises(InputError, match="fps must be a positive number"):
        StoreWriter(url, embodiment="dexh13", fps=0)
    with pytest.raises(InputError, match="frame must be one of"):
        StoreWriter(url, embodiment="dexh13", fps=10, frame="robot")
    with pytest.raises(InputError, match="embodiment must be"):
        StoreWriter(url, embodiment="", fps=10)
    with pytest.raises(InputError, match="JSON-serialisable"):
        StoreWriter(url, embodiment="dexh13", fps=10, provenance={"x": object()})
    assert os.listdir(tmp_path) == []


def _bad(episode: Episode, **changes) -> Episode:
    for key, value in changes.items():
        setattr(episode, key, value)
    return episode


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda e: _bad(e, jaas=e.jaas[:, :107]), r"episode 1: jaas has shape \(5, 107\), expected \(5, 108\)"),
        (lambda e: _bad(e, jaas=e.jaas[:0]), r"jaas has shape \(0, 108\), expected \(T, 108\) with T >= 1"),
        (lambda e: _bad(e, native=e.native[:4]), r"native has shape \(4, 19\), expected \(5, 19\)"),
        (lambda e: _bad(e, native=e.native[:, :3]), r"native has shape \(5, 3\), expected \(5, 19\)"),
        (lambda e: _bad(e, jaas_mask=e.jaas_mask[:, :100]), r"jaas_mask has shape \(5, 100\), expected \(5, 108\)"),
        (lambda e: _bad(e, jaas_mask=e.jaas_mask * 0.5), r"jaas_mask has dtype float64, expected bool"),
        (lambda e: _bad(e, native=e.native.astype(str)), r"native has dtype <U\d+, expected float32"),
        (lambda e: _bad(e, image=e.image.astype(np.float32)), r"image has dtype float32, expected uint8"),
        (lambda e: _bad(e, image=e.image[:, :7]), r"image has shape \(5, 7, 6, 3\), expected \(5, 8, 6, 3\)"),
        (lambda e: _bad(e, image=None), r"episode 1: has no image but the first episode did"),
        (lambda e: _bad(e, tactile=np.zeros((5, 2), np.float32)), r"has tactile but the first episode did not"),
        (lambda e: _bad(e, domain=3), r"domain must be a string, got int"),
        (lambda e: _bad(e, domain=""), r"domain is empty"),
    ],
)
def test_add_rejects_bad_episodes(tmp_path, change, message):
    rng = np.random.default_rng(7)
    url = str(tmp_path / "a.zarr")
    with pytest.raises(InputError, match=message), StoreWriter(url, embodiment="dexh13", fps=10) as writer:
        writer.add(make_episode(rng, 3))
        writer.add(change(make_episode(rng, 5)))
    assert os.listdir(tmp_path) == []


def test_add_names_the_frame_of_a_non_finite_value(tmp_path):
    rng = np.random.default_rng(8)
    episode = make_episode(rng, 9)
    episode.jaas[6, 40] = np.nan
    with pytest.raises(InputError, match=r"episode 0: jaas has a NaN or inf at frame 6"):
        write_store(str(tmp_path / "a.zarr"), [episode], embodiment="dexh13", fps=10)
    episode = make_episode(rng, 9, points=4)
    episode.object_points[2, 1] = np.inf
    with pytest.raises(InputError, match=r"object_points has a NaN or inf at point 2"):
        write_store(str(tmp_path / "a.zarr"), [episode], embodiment="dexh13", fps=10)
