"""Commanded actions (store v2): windows read data/action where a store records it and the next states where it
does not; a merge keeps commands beside human data; version 1 stores still open; episode origins."""

from __future__ import annotations

import numpy as np
import pytest
import zarr
from hypothesis import given
from hypothesis import strategies as st

from advdex_common.errors import InputError
from advdex_common.store import Episode, WindowDataset, merge_stores, open_store, write_store
from advdex_common.store.origin import SimOrigin


def episodes(lengths, commanded: bool):
    """Frame f of episode e: state jaas[:, 0] = 1000 e + f; its command (when ``commanded``) action[:, 0] =
    1000 e + f + 0.5, i.e. half-way to the next state, so a window shows which of the two it read."""
    out = []
    for e, n in enumerate(lengths):
        jaas = np.zeros((n, 108), np.float32)
        jaas[:, 0] = 1000 * e + np.arange(n)
        mask = np.zeros((n, 108), bool)
        mask[:, 0] = True
        action = jaas + np.float32(0.5) if commanded else None
        out.append(
            Episode(
                jaas,
                mask,
                jaas[:, :5].copy(),
                "d",
                "t",
                "i",
                action=action,
                action_mask=mask.copy() if commanded else None,
                origin=f"file{e}.npz",
            )
        )
    return out


def test_a_window_reads_the_commands_of_frames_t_onward(tmp_path):
    store = open_store(write_store(str(tmp_path / "s.zarr"), episodes([4, 6], True), embodiment="dexh13", fps=10))
    assert store.has_actions and store.attrs["version"] == 2
    w = WindowDataset(store, horizon=3).window(0, 1)
    np.testing.assert_array_equal(w["action"][:, 0], [1.5, 2.5, 3.5])
    np.testing.assert_array_equal(w["is_pad"], [False, False, True])  # no command follows the last frame
    last = WindowDataset(store, horizon=3).window(1, 5)
    np.testing.assert_array_equal(last["action"][:, 0], [1005.5] * 3)
    assert last["is_pad"].all()


def test_without_commands_a_window_is_the_next_states(tmp_path):
    store = open_store(write_store(str(tmp_path / "s.zarr"), episodes([4, 6], False), embodiment="mano", fps=10))
    assert not store.has_actions
    ds = WindowDataset(store, horizon=3)
    for e, n in enumerate((4, 6)):
        for t in range(n):
            future = np.arange(t + 1, t + 4)
            w = ds.window(e, t)
            np.testing.assert_array_equal(w["action"][:, 0], 1000 * e + np.minimum(future, n - 1))
            np.testing.assert_array_equal(w["is_pad"], future >= n)


def test_a_merge_gives_commandless_episodes_their_next_states(tmp_path):
    robot = write_store(str(tmp_path / "r.zarr"), episodes([5], True), embodiment="dexh13", fps=10)
    human = write_store(str(tmp_path / "h.zarr"), episodes([3, 4], False), embodiment="mano", fps=10)
    merged = open_store(merge_stores([robot, human], str(tmp_path / "m.zarr")))
    assert merged.has_actions and merged.origins == ["file0.npz", "file0.npz", "file1.npz"]
    ours = WindowDataset(merged, horizon=4)
    for source, offset in ((open_store(robot), 0), (open_store(human), 1)):
        theirs = WindowDataset(source, horizon=4)
        for e in range(source.n_episodes):
            for t in range(int(np.diff(np.r_[0, source.episode_ends])[e])):
                a, b = ours.window(e + offset, t), theirs.window(e, t)
                for key in ("action", "action_mask", "is_pad"):
                    np.testing.assert_array_equal(a[key], b[key])


def test_a_version_1_store_opens_without_commands(tmp_path):
    url = write_store(str(tmp_path / "s.zarr"), episodes([4], False), embodiment="mano", fps=10)
    group = zarr.open_group(url, mode="r+")
    group.attrs["version"] = 1
    del group["meta/episode_origin"]
    store = open_store(url)
    assert not store.has_actions and store.origins == [""]
    np.testing.assert_array_equal(WindowDataset(store, horizon=2).window(0, 0)["action"][:, 0], [1, 2])


def test_an_action_without_its_mask_is_refused(tmp_path):
    bad = episodes([3], True)[0]
    bad.action_mask = None
    with pytest.raises(InputError, match="action and action_mask must be given together"):
        write_store(str(tmp_path / "s.zarr"), [bad], embodiment="dexh13", fps=10)


def test_a_store_with_data_action_but_no_mask_is_refused(tmp_path):
    url = write_store(str(tmp_path / "s.zarr"), episodes([3], True), embodiment="dexh13", fps=10)
    del zarr.open_group(url, mode="r+")["data/action_mask"]
    with pytest.raises(InputError, match="data/action is present but data/action_mask is missing"):
        open_store(url)


@given(
    st.text(st.characters(blacklist_characters=",="), min_size=1),
    st.sampled_from(["default", "unseen_env"]),
    st.integers(0, 3),
    st.integers(0, 2**64 - 1),
)
def test_a_sim_origin_survives_its_text(task, variant, region, seed):
    origin = SimOrigin(task, variant, region, seed)
    assert SimOrigin.parse(str(origin)) == origin


@pytest.mark.parametrize("text", ["", "a.npz", "advdex-eval:task=x", "advdex-eval:task=x,variant=v,region=a,seed=1"])
def test_other_origins_are_not_sim_states(text):
    assert SimOrigin.parse(text) is None
