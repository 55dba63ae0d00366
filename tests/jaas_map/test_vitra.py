"""``--from vitra``: VITRA's pickled episode dicts, read by a restricted unpickler; per-hand masks from
``kept_frames``; keypoints that reproduce the episode's own world joints (VITRA's left-hand convention)."""

from pathlib import Path

import numpy as np
from tests.jaas_map.conftest import run
from tests.jaas_map.test_errors import convert_fails

from advdex_common import jaas
from advdex_common.store import open_store
from jaas_map.readers.safe_pickle import load_pickled_npy

FIXTURE = Path(__file__).with_name("data") / "vitra_episode.npy"


def test_a_vitra_episode_becomes_a_masked_store_whose_keypoints_are_its_joints(tmp_path):
    run(f"jaas-map --from vitra {FIXTURE} --fps 30 --out v.zarr | jaas-map keypoints --out k.npz", tmp_path, check=True)
    store = open_store(str(tmp_path / "v.zarr"))
    episode = load_pickled_npy(FIXTURE)
    assert store.domains == ["human_video"] and store.instructions == ["Pick up the cup."]  # anno_type's hand
    mask, keypoints = store.load("jaas_mask"), np.load(tmp_path / "k.npz")["keypoints"]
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
    run("jaas-map --from vitra eps --fps 30 --out d.zarr", tmp_path, check=True)
    mask = open_store(str(tmp_path / "d.zarr")).load("jaas_mask")
    assert not mask[:, jaas.hand_slice("left")].any() and mask[:, jaas.hand_slice("right")].any()


def test_anything_but_numpy_and_plain_data_in_the_pickle_is_refused(tmp_path):
    np.save(tmp_path / "x.npy", {"right": {"kept_frames": Path("/etc")}}, allow_pickle=True)
    convert_fails(tmp_path, "--from vitra x.npy --fps 30", "x.npy", "pathlib", "not admitted")
    np.save(tmp_path / "y.npy", np.zeros(3))
    convert_fails(tmp_path, "--from vitra y.npy --fps 30", "y.npy", "expected one pickled object")
    episode = load_pickled_npy(FIXTURE)
    episode["right"]["global_orient_worldspace"][1] *= 2.0
    np.save(tmp_path / "z.npy", episode, allow_pickle=True)
    convert_fails(tmp_path, "--from vitra z.npy --fps 30", "'right.global_orient_worldspace' at frame 1", "rotation")
