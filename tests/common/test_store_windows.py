"""WindowDataset: window contents, edge repetition, episode boundaries, split, one image chunk per item."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import zarr
from hypothesis import given, settings
from hypothesis import strategies as st
from zarr.storage import LocalStore, WrapperStore

from advdex_common.errors import InputError
from advdex_common.store import Episode, WindowDataset, open_store, split_episodes, write_store


def coded_episodes(lengths, tactile=False):
    """Frame f of episode e has jaas[:, 0] = 1000 e + f and image value (e + f) % 256: easy to trace."""
    episodes = []
    for e, n in enumerate(lengths):
        f = np.arange(n)
        jaas = np.zeros((n, 108), np.float32)
        jaas[:, 0] = 1000 * e + f
        mask = np.zeros((n, 108), bool)
        mask[:, 0] = f % 2 == 0
        image = np.broadcast_to(((e + f) % 256).astype(np.uint8)[:, None, None, None], (n, 4, 4, 3))
        episodes.append(
            Episode(
                jaas,
                mask,
                jaas[:, :5].copy(),
                f"d{e % 2}",
                f"task{e}",
                f"do {e}",
                image=image,
                tactile=jaas[:, :2].copy() if tactile else None,
            )
        )
    return episodes


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    url = str(tmp_path_factory.mktemp("w") / "s.zarr")
    return open_store(
        write_store(url, coded_episodes([5, 1, 40, 3], tactile=True), embodiment="mano", fps=30, image_chunk_frames=4)
    )


def test_start_middle_end_of_an_episode(store):
    ds = WindowDataset(store, horizon=3)
    first = ds.window(0, 0)
    np.testing.assert_array_equal(first["state"][0], 0)
    np.testing.assert_array_equal(first["action"][:, 0], [1, 2, 3])
    np.testing.assert_array_equal(first["is_pad"], [False, False, False])
    np.testing.assert_array_equal(first["action_mask"][:, 0], [False, True, False])
    middle = ds.window(0, 3)
    np.testing.assert_array_equal(middle["action"][:, 0], [4, 4, 4])  # last frame repeated, never episode 1
    np.testing.assert_array_equal(middle["is_pad"], [False, True, True])
    np.testing.assert_array_equal(middle["action_mask"][:, 0], [True, True, True])
    last = ds.window(0, 4)
    np.testing.assert_array_equal(last["action"][:, 0], [4, 4, 4])
    np.testing.assert_array_equal(last["is_pad"], [True, True, True])
    single = ds.window(1, 0)
    np.testing.assert_array_equal(single["action"][:, 0], [1000] * 3)
    assert single["is_pad"].all()
    item = ds.window(2, 7)
    assert item["state"].shape == (108,) and item["state"].dtype == np.float32
    assert item["state_mask"].dtype == bool and item["action"].shape == (3, 108) and item["is_pad"].dtype == bool
    assert item["image"].shape == (4, 4, 3) and item["image"].dtype == np.uint8 and item["image"][0, 0, 0] == 9
    np.testing.assert_array_equal(item["tactile"], [2007, 0])
    assert (item["episode"], item["frame"], item["task"], item["domain"], item["instruction"]) == (
        2,
        7,
        "task2",
        "d0",
        "do 2",
    )


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_every_window_follows_the_edge_rule(store, data):
    horizon = data.draw(st.integers(1, 50))
    ds = WindowDataset(store, horizon=horizon, images=False)
    i = data.draw(st.integers(0, len(ds) - 1))
    item = ds[i]
    e, t = item["episode"], item["frame"]
    length = len(range(*store.episode_slice(e).indices(store.n_frames)))
    future = np.arange(t + 1, t + 1 + horizon)
    np.testing.assert_array_equal(item["action"][:, 0], 1000 * e + np.minimum(future, length - 1))
    np.testing.assert_array_equal(item["is_pad"], future >= length)
    np.testing.assert_array_equal(item["action_mask"][:, 0], np.minimum(future, length - 1) % 2 == 0)
    assert item["state"][0] == 1000 * e + t and "image" not in item


def test_items_enumerate_every_frame_in_order(store):
    ds = WindowDataset(store, horizon=2)
    assert len(ds) == store.n_frames == 49
    pairs = [(ds[i]["episode"], ds[i]["frame"]) for i in range(len(ds))]
    assert pairs == [(e, t) for e, n in enumerate([5, 1, 40, 3]) for t in range(n)]
    assert ds[-1]["episode"] == 3
    with pytest.raises(IndexError):
        ds[len(ds)]
    with pytest.raises(IndexError):
        ds.window(0, 5)


@given(st.integers(1, 60), st.floats(0, 0.9), st.integers(0, 2**32 - 1))
def test_split_is_deterministic_disjoint_and_covering(n, fraction, seed):
    train, val = split_episodes(n, fraction, seed)
    again = split_episodes(n, fraction, seed)
    assert np.array_equal(train, again[0]) and np.array_equal(val, again[1])
    assert set(train).isdisjoint(val) and sorted([*train, *val]) == list(range(n))
    assert len(train) >= 1
    if fraction > 0 and n >= 2:
        assert len(val) >= 1


def test_split_datasets(store):
    train = WindowDataset(store, split="train", val_fraction=0.5, seed=3)
    val = WindowDataset(store, split="val", val_fraction=0.5, seed=3)
    assert len(val.episodes) == 2 and set(train.episodes).isdisjoint(val.episodes)
    assert len(train) + len(val) == store.n_frames
    assert {val[i]["episode"] for i in range(len(val))} == set(val.episodes)
    with pytest.raises(InputError, match="split must be one of"):
        WindowDataset(store, split="test")
    with pytest.raises(InputError, match="horizon must be a positive integer"):
        WindowDataset(store, horizon=0)


class CountingStore(WrapperStore):
    """Records every key read."""

    reads: list[str]

    async def get(self, key, prototype, byte_range=None):
        self.reads.append(key)
        return await super().get(key, prototype, byte_range)


def test_an_item_reads_one_image_chunk(store):
    ds = WindowDataset(open_store(store.url), horizon=4)
    counting = CountingStore(LocalStore(store.url, read_only=True))
    counting.reads = []
    ds.store.arrays.image = zarr.open_array(counting, path="data/image", mode="r")
    counting.reads.clear()
    item = ds.window(2, 30)
    assert counting.reads == ["data/image/c/9/0/0/0"]  # row 6 + 30 = 36, in the chunk of rows 36-39
    assert item["image"][0, 0, 0] == 32


def test_torch_dataloader_collates_items(store):
    loader = torch.utils.data.DataLoader(WindowDataset(store, horizon=4), batch_size=8, shuffle=True)
    batch = next(iter(loader))
    assert batch["action"].shape == (8, 4, 108) and batch["image"].shape == (8, 4, 4, 3)
    assert len(batch["instruction"]) == 8


@given(data=st.data(), history=st.integers(1, 6))
@settings(max_examples=60, deadline=None)
def test_history_windows_match_hand_built_ones(store, data, history):
    """history / history_mask hold the frames t-K+1 .. t-1 of the same episode, oldest first, with the episode's
    first frame repeated before its start (diffusion_policy's padding), never a frame of the episode before."""
    windows = WindowDataset(store, horizon=3, history=history)
    e = data.draw(st.integers(0, store.n_episodes - 1))
    n = store.episode_slice(e).stop - store.episode_slice(e).start
    t = data.draw(st.integers(0, n - 1))
    item = windows.window(e, t)
    expected = [1000 * e + max(f, 0) for f in range(t - history + 1, t)]  # jaas[:, 0] codes (episode, frame)
    assert item["history"].shape == item["history_mask"].shape == (history - 1, 108)
    assert item["history"][:, 0].tolist() == expected
    assert item["history_mask"][:, 0].tolist() == [max(f, 0) % 2 == 0 for f in range(t - history + 1, t)]
    assert item["state"][0] == 1000 * e + t  # the current state is not part of the history


def test_history_must_be_positive(store):
    with pytest.raises(InputError, match="history must be a positive integer"):
        WindowDataset(store, history=0)
