"""``--from lerobot`` on a data set the lerobot package wrote (tests/jaas_map/data/make_lerobot_dataset.py): the
``image`` camera pixel for pixel, the ``video`` camera within codec error and at the right frames, ``--camera``,
``--image-size``, ``--actions action``, and unreadable cameras as one-line errors."""

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from tests.conftest import invoke
from tests.jaas_map.data.make_lerobot_dataset import expected_lerobot_frames
from tests.jaas_map.lerobot_fixture import FIXTURE, GRIPPER_MAPPING, expected, gripper_jaas

from advdex_common.store import open_store
from jaas_map.cli import main
from jaas_map.convert import ConvertOptions, convert
from jaas_map.images import resize_images
from jaas_map.video import Mp4Writer

# lerobot's AV1 at CRF 30 on these 64 x 48 frames: max 6, mean 1.5 levels off; any other frame is >= 30 off
VIDEO_MAX_ERROR, VIDEO_MEAN_ERROR = 12, 3.0
V21_VIDEO_PATH = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"


@pytest.fixture
def mapping(tmp_path) -> str:
    (tmp_path / "map.yaml").write_text(GRIPPER_MAPPING)
    return str(tmp_path / "map.yaml")


def lerobot_store(tmp_path, mapping, dataset=FIXTURE, **options):
    out = convert([str(dataset)], str(tmp_path / "s.zarr"), ConvertOptions("lerobot", mapping=mapping, **options))
    return open_store(out)


def test_image_camera_comes_through_pixel_for_pixel(tmp_path, mapping):
    store = lerobot_store(tmp_path, mapping, camera="wrist")
    assert store.n_episodes == 2 and store.fps == 15 and store.tasks == ["push the cube", "open the drawer"]
    np.testing.assert_array_equal(store.load("image"), expected("wrist"))
    assert "data/image is LeRobot camera observation.images.wrist (image feature)" in store.attrs["provenance"]["notes"]
    np.testing.assert_allclose(store.load("jaas"), gripper_jaas(expected("state")), atol=1e-6)


def test_video_camera_within_codec_error_at_the_right_frames(tmp_path, mapping):
    images = lerobot_store(tmp_path, mapping, camera="observation.images.top").load("image").astype(float)
    truth = expected("top").astype(float)
    error = np.abs(images - truth)
    assert error.max() <= VIDEO_MAX_ERROR and error.mean() <= VIDEO_MEAN_ERROR
    distance = np.abs(images[:, None] - truth[None]).mean(axis=(2, 3, 4))  # every decoded frame vs every true one
    np.testing.assert_array_equal(distance.argmin(axis=1), np.arange(len(truth)))


def test_image_size_resizes_bilinearly(tmp_path, mapping):
    images = lerobot_store(tmp_path, mapping, camera="wrist", image_size=16).load("image")
    assert images.shape == (7, 16, 16, 3)
    np.testing.assert_array_equal(images, resize_images(expected("wrist"), 16))


def test_actions_from_the_action_column(tmp_path, mapping):
    store = lerobot_store(tmp_path, mapping, camera="none", actions="action")
    assert not store.has_images and store.has_actions
    assert store.attrs["provenance"]["notes"] == [
        "LeRobot cameras not converted (--camera none): observation.images.top, observation.images.wrist"
    ]
    action, _ = store.actions()
    np.testing.assert_allclose(action, gripper_jaas(expected("action")), atol=1e-6)
    np.testing.assert_allclose(store.load("jaas"), gripper_jaas(expected("state")), atol=1e-6)


def test_several_cameras_need_camera(tmp_path, mapping):
    result = invoke(main, "--from", "lerobot", "--mapping", mapping, FIXTURE, "--out", tmp_path / "s.zarr")
    assert result.one_line_error, result.stderr
    assert "observation.images.top, observation.images.wrist" in result.stderr and "--camera" in result.stderr
    result = invoke(
        main, "--from", "lerobot", "--mapping", mapping, FIXTURE, "--out", tmp_path / "s.zarr", "--camera", "side"
    )
    assert result.one_line_error and "no camera feature 'side'" in result.stderr
    assert not (tmp_path / "s.zarr").exists()


def broken_copy(tmp_path) -> Path:
    dataset = tmp_path / "ds"
    shutil.copytree(FIXTURE, dataset)
    return dataset


def test_unreadable_image_bytes_are_exit_2(tmp_path, mapping):
    dataset = broken_copy(tmp_path)
    data = dataset / "data" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(data)
    cells = table["observation.images.wrist"].to_pylist()
    cells[2] = {"bytes": cells[2]["bytes"][:40], "path": cells[2]["path"]}  # a truncated PNG
    column = table.schema.get_field_index("observation.images.wrist")
    pq.write_table(table.set_column(column, "observation.images.wrist", pa.array(cells)), data)
    result = invoke(
        main, "--from", "lerobot", "--mapping", mapping, dataset, "--out", tmp_path / "s.zarr", "--camera", "wrist"
    )
    assert result.one_line_error, result.stderr
    assert "observation.images.wrist of episode 0 frame 2: not a decodable image" in result.stderr
    assert not (tmp_path / "s.zarr").exists()


@pytest.mark.parametrize(("damage", "message"), [("missing", "is missing"), ("garbage", "ffmpeg cannot decode")])
def test_unreadable_video_is_exit_2(tmp_path, mapping, damage, message):
    dataset = broken_copy(tmp_path)
    video = dataset / "videos" / "observation.images.top" / "chunk-000" / "file-000.mp4"
    if damage == "missing":
        video.unlink()
    else:
        video.write_bytes(b"not an mp4 at all" * 10)
    result = invoke(
        main, "--from", "lerobot", "--mapping", mapping, dataset, "--out", tmp_path / "s.zarr", "--camera", "top"
    )
    assert result.one_line_error and message in result.stderr, result.stderr
    assert not (tmp_path / "s.zarr").exists()


def test_v21_per_episode_videos(tmp_path, mapping):
    """LeRobot v2.1 stores one mp4 per episode (``videos/chunk-000/KEY/episode_000001.mp4``), each from 0 s."""
    dataset = broken_copy(tmp_path)
    info = json.loads((dataset / "meta" / "info.json").read_text())
    info.update(codebase_version="v2.1", video_path=V21_VIDEO_PATH)
    (dataset / "meta" / "info.json").write_text(json.dumps(info))
    shutil.rmtree(dataset / "videos")
    shutil.rmtree(dataset / "meta" / "episodes")  # v2.1 keeps episodes.jsonl, which locating videos does not need
    for e, episode in enumerate(expected_lerobot_frames()):
        path = dataset / V21_VIDEO_PATH.format(episode_chunk=0, video_key="observation.images.top", episode_index=e)
        path.parent.mkdir(parents=True, exist_ok=True)
        writer = Mp4Writer(str(path), *episode["top"].shape[1:3], fps=15)
        writer.write(episode["top"])
        writer.close()
    images = lerobot_store(tmp_path, mapping, dataset=dataset, camera="top").load("image").astype(int)
    error = np.abs(images - expected("top"))
    assert error.max() <= VIDEO_MAX_ERROR and error.mean() <= VIDEO_MEAN_ERROR


def test_lerobot_options_with_another_source_are_refused(tmp_path):
    result = invoke(main, "--from", "mano", tmp_path / "x.npz", "--camera", "top", "--actions", "action")
    assert result.one_line_error and "--camera, --actions action: only with --from lerobot" in result.stderr
