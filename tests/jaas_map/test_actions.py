"""Commanded actions and origins of native .npz episodes (the keys advdex-eval demos writes)."""

from __future__ import annotations

import numpy as np
import pytest

from advdex_common.errors import InputError
from advdex_common.store import open_store
from advdex_retarget import mapped_embodiment
from jaas_map.convert import ConvertOptions, convert
from jaas_map.examples import example_episode


def write_episode(path, **extra):
    arrays = {**example_episode("dexh13", seed=0, frames=10, image_size=16), **extra}
    np.savez(path, **arrays)
    return arrays


def test_the_commands_become_jaas_actions(tmp_path):
    qpos = example_episode("dexh13", seed=0, frames=10, image_size=16)["qpos"]
    command = qpos.copy()
    command[:, 6:] += 0.05  # squeezing past where the joints stopped
    write_episode(tmp_path / "a.npz", action=command)
    store = open_store(convert([str(tmp_path / "a.npz")], str(tmp_path / "a.zarr"), ConvertOptions("dexh13")))
    hand = mapped_embodiment("dexh13")  # the DexH13's default finger map (its slots), as jaas-map converts
    expected, mask = hand.to_jaas(np.concatenate([command, np.zeros_like(command)], 1), ("right",))
    action, action_mask = store.actions()
    np.testing.assert_allclose(action, expected, atol=1e-6)
    assert (action_mask == mask).all() and (action != store.load("jaas")).any()
    assert store.origins == [str(tmp_path / "a.npz")]


def test_a_command_of_the_wrong_width_is_refused(tmp_path):
    qpos = example_episode("dexh13", seed=0, frames=10, image_size=16)["qpos"]
    write_episode(tmp_path / "a.npz", action=qpos[:, :7])
    with pytest.raises(InputError, match=r"'action' has shape \(10, 7\), expected \(T, 19\)"):
        convert([str(tmp_path / "a.npz")], str(tmp_path / "a.zarr"), ConvertOptions("dexh13"))


def test_a_simulated_demo_records_its_initial_state(tmp_path):
    write_episode(
        tmp_path / "a.npz",
        task="push_cube",
        variant="unseen_env",
        region=np.array(2),
        episode_seed=np.array(2**40 + 1, np.int64),
    )
    store = open_store(convert([str(tmp_path / "a.npz")], str(tmp_path / "a.zarr"), ConvertOptions("dexh13")))
    assert store.origins == [f"advdex-eval:task=push_cube,variant=unseen_env,region=2,seed={2**40 + 1}"]
    assert not store.has_actions
