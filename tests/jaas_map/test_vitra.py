"""``--from vitra``: VITRA's pickled episode dicts, read by a restricted unpickler; per-hand masks from
``kept_frames``; keypoints that reproduce the episode's own world joints (VITRA's left-hand convention)."""

import re
from pathlib import Path

import numpy as np
import pytest

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_common.store import open_store
from jaas_map.convert import ConvertOptions, convert
from jaas_map.keypoints import store_keypoints
from jaas_map.readers.safe_pickle import load_pickled_npy

FIXTURE = Path(__file__).with_name("data") / "vitra_episode.npy"


def convert_vitra(inputs: list, out: Path):
    """Converted in this process (a CLI run costs seconds; test_keypoints_export runs the commands)."""
    return open_store(convert([str(p) for p in inputs], str(out), ConvertOptions("vitra", fps=30.0, quiet=True)))


def refused(tmp_path: Path, episode, *expected: str) -> None:
    np.save(tmp_path / "bad.npy", episode, allow_pickle=True)
    for text in expected:
        with pytest.raises(InputError, match=re.escape(text)):
            convert_vitra([tmp_path / "bad.npy"], tmp_path / "bad.zarr")
    assert not (tmp_path / "bad.zarr").exists()


def test_a_vitra_episode_becomes_a_masked_store_whose_keypoints_are_its_joints(tmp_path):
    store = convert_vitra([FIXTURE], tmp_path / "v.zarr")
    episode = load_pickled_npy(FIXTURE)
    assert store.domains == ["human_video"] and store.instructions == ["Pick up the cup."]  # anno_type's hand
    mask, keypoints = store.load("jaas_mask"), store_keypoints(store)[0]
    for k, side in enumerate(jaas.HANDS):
        kept = np.asarray(episode[side]["kept_frames"], bool)
        assert mask[kept][:, jaas.hand_slice(side)].all() and not mask[~kept][:, jaas.hand_slice(side)].any()
        np.testing.assert_allclose(keypoints[kept, k], episode[side]["joints_worldspace"][kept], atol=1e-6)
        assert np.isnan(keypoints[~kept, k]).all()


def test_a_directory_of_episodes_and_the_hand_never_kept(tmp_path):
    episode = load_pickled_npy(FIXTURE)
    episode["left"]["kept_frames"] = [0] * 5
    episode["left"]["hand_pose"] = np.zeros((5, 15, 3, 3))  # placeholders of a hand never seen: not read
    (tmp_path / "eps").mkdir()
    np.save(tmp_path / "eps" / "a.npy", episode, allow_pickle=True)
    mask = convert_vitra([tmp_path / "eps"], tmp_path / "d.zarr").load("jaas_mask")
    assert not mask[:, jaas.hand_slice("left")].any() and mask[:, jaas.hand_slice("right")].any()


def test_anything_but_numpy_and_plain_data_in_the_pickle_is_refused(tmp_path):
    refused(tmp_path, {"right": {"kept_frames": Path("/etc")}}, "bad.npy", "pathlib", "not admitted")
    refused(tmp_path, np.zeros(3), "expected one pickled object")
    episode = load_pickled_npy(FIXTURE)
    episode["right"]["global_orient_worldspace"][1] *= 2.0
    refused(tmp_path, episode, "'right.global_orient_worldspace' at frame 1 is not a rotation matrix")
    del episode["right"]["hand_pose"]
    refused(tmp_path, episode, "right hand lacks hand_pose")
