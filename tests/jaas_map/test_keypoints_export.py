"""``jaas-map keypoints`` (the canonical hand's FK of every frame) and ``jaas-map export --format
diffusion_policy`` (a Zarr v2 replay buffer, read back here by zarr's v2 reader)."""

import json

import numpy as np
import zarr
from scipy.spatial.transform import Rotation
from tests.conftest import invoke
from tests.jaas_map.hand_oracle import chain_keypoints

from advdex_common import jaas
from advdex_common.skeleton import j0 as template_j0
from advdex_common.store import open_store
from jaas_map.cli import main
from jaas_map.convert import ConvertOptions, convert
from jaas_map.keypoints import store_keypoints

# float32 JAAS slots: a position rounds at ~1e-8 m, an angle at ~1e-7 rad; over a 0.2 m chain that is < 1e-6 m
KEYPOINT_TOLERANCE_M = 1e-5


def mano_keypoints(episode: dict, side: str) -> np.ndarray:
    """What MANO's joint chain (mean shape) gives for the file's own parameters."""
    frames = len(episode["transl"])
    orient = Rotation.from_rotvec(episode["global_orient"]).as_matrix()
    local = Rotation.from_rotvec(episode["hand_pose"].reshape(-1, 3)).as_matrix().reshape(frames, 15, 3, 3)
    return chain_keypoints(orient, local, episode["transl"] + template_j0(side), side)


def test_keypoints_of_a_mano_store_are_the_mano_joints_and_nan_where_masked(tmp_path, mano_episode):
    right = mano_episode
    left = {**mano_episode, "hand_pose": mano_episode["hand_pose"][::-1], "transl": mano_episode["transl"] + 0.1}
    both = {
        f"{s}_{k}": e[k]
        for s, e in (("right", right), ("left", left))
        for k in ("global_orient", "hand_pose", "transl")
    }
    valid = np.ones(12, bool)
    valid[3] = False
    np.savez(tmp_path / "two.npz", **both, left_valid=valid, fps=np.array(30.0))
    store = open_store(convert([str(tmp_path / "two.npz")], str(tmp_path / "s.zarr"), ConvertOptions("mano")))
    points, observed = store_keypoints(store)
    assert points.shape == (12, 2, 21, 3) and points.dtype == np.float32
    np.testing.assert_allclose(points[:, 0], mano_keypoints(right, "right"), atol=KEYPOINT_TOLERANCE_M)
    np.testing.assert_allclose(points[valid, 1], mano_keypoints(left, "left")[valid], atol=KEYPOINT_TOLERANCE_M)
    assert np.isnan(points[3, 1]).all() and not observed[3, 1].any() and observed[valid].all()


def test_the_commands_write_keypoints_and_a_v2_replay_buffer(tmp_path, mano_episode):
    np.savez(tmp_path / "a.npz", **mano_episode)
    np.savez(tmp_path / "b.npz", **{**mano_episode, "instruction": "öffne die Dose"})
    paths = [str(tmp_path / name) for name in ("a.npz", "b.npz", "s.zarr", "k.npz", "dp.zarr")]
    for args in (
        ["convert", "--from", "mano", *paths[:2], "--out", paths[2]],
        ["keypoints", "--out", paths[3]],
        ["export", paths[2], "--format", "diffusion_policy", "--out", paths[4]],
    ):
        result = invoke(main, *args, stdin=paths[2] + "\n")  # keypoints reads the store's path on stdin
        assert result.code == 0, result.stderr
    assert invoke(main, "export", paths[2], "--format", "lerobot2", "--out", paths[4]).code == 2
    store = open_store(str(tmp_path / "s.zarr"))
    saved = np.load(tmp_path / "k.npz")
    np.testing.assert_array_equal(saved["keypoints"], store_keypoints(store)[0])
    assert list(saved["hands"]) == list(jaas.HANDS) and saved["keypoint_names"][4] == "thumb_tip"
    assert json.loads((tmp_path / "dp.zarr" / "meta" / "episode_instruction" / ".zarray").read_text())["filters"] == [
        {"id": "vlen-utf8"}
    ]
    replay = zarr.open_group(str(tmp_path / "dp.zarr"), mode="r", zarr_format=2)
    np.testing.assert_array_equal(replay["meta/episode_ends"][:], store.episode_ends)
    np.testing.assert_array_equal(replay["data/state"][:], store.load("jaas"))
    np.testing.assert_array_equal(replay["data/image"][:], store.arrays.image[:])
    action, action_mask = store.actions()
    np.testing.assert_array_equal(replay["data/action"][:], action)
    np.testing.assert_array_equal(replay["data/action_mask"][:], action_mask)
    assert (
        list(replay["meta/episode_instruction"][:]) == store.instructions == ["pick up the red ball", "öffne die Dose"]
    )
    assert replay.attrs["jaas_store"]["embodiment"] == "mano"
