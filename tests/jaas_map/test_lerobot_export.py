"""``jaas-map export --format lerobot``: the v3.0 layout lerobot reads (checked by hand with the lerobot package:
tests/jaas_map/data/load_with_lerobot.py), and a round trip through our own ``--from lerobot``."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from tests.conftest import invoke
from tests.jaas_map.lerobot_fixture import FIXTURE, GRIPPER_MAPPING

from advdex_common import jaas
from advdex_common.store import open_store
from jaas_map.cli import main
from jaas_map.convert import ConvertOptions, convert
from jaas_map.export.lerobot import CAMERA, export_lerobot

# the export's own native column, by the names it gives the elements
EXPORT_MAPPING = """
embodiment: gripper
hands:
  right:
    column: observation.native
    wrist_position: [right.wrist.x, right.wrist.y, right.wrist.z]
    wrist_rotation: [right.wrist.rx, right.wrist.ry, right.wrist.rz]
    joints: {width: right.width}
"""
CODEC_MAX_ERROR, CODEC_MEAN_ERROR = 12, 3.0  # H.264 4:4:4 at CRF 12 of already decoded AV1 frames


@pytest.fixture
def exported(tmp_path):
    (tmp_path / "source.yaml").write_text(GRIPPER_MAPPING)
    options = ConvertOptions("lerobot", mapping=str(tmp_path / "source.yaml"), camera="top", actions="action")
    store = open_store(convert([str(FIXTURE)], str(tmp_path / "s.zarr"), options))
    return store, Path(export_lerobot(store, str(tmp_path / "export")))


def test_export_has_the_v3_layout(exported):
    store, root = exported
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 15 and info["robot_type"] == "gripper"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (2, 7, 2)
    assert info["features"]["observation.state"] == {"dtype": "float32", "shape": [108], "names": list(jaas.SLOT_NAMES)}
    assert info["features"][CAMERA]["dtype"] == "video" and info["features"][CAMERA]["shape"] == [48, 64, 3]
    data = pq.read_table(root / info["data_path"].format(chunk_index=0, file_index=0))
    assert data["timestamp"].to_pylist() == pytest.approx([0, 1 / 15, 2 / 15, 3 / 15, 0, 1 / 15, 2 / 15])
    assert data["episode_index"].to_pylist() == [0, 0, 0, 0, 1, 1, 1] and data["index"].to_pylist() == list(range(7))
    tasks = pq.read_table(root / "meta" / "tasks.parquet")
    assert tasks["task"].to_pylist() == ["push the cube", "open the drawer"]
    assert tasks["task_index"].to_pylist() == [0, 1]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]  # lerobot indexes by the text
    episodes = pq.read_table(root / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["dataset_from_index"] for e in episodes] == [0, 4] and [e["length"] for e in episodes] == [4, 3]
    assert episodes[1][f"videos/{CAMERA}/from_timestamp"] == pytest.approx(4 / 15)
    action, _ = store.actions()
    np.testing.assert_array_equal(np.asarray(data["action"].to_pylist(), np.float32), action)


def test_round_trip_through_our_reader(exported, tmp_path):
    store, root = exported
    (tmp_path / "export.yaml").write_text(EXPORT_MAPPING)
    options = ConvertOptions("lerobot", mapping=str(tmp_path / "export.yaml"))
    back = open_store(convert([str(root)], str(tmp_path / "back.zarr"), options))
    assert back.n_episodes == 2 and back.fps == store.fps and back.instructions == store.instructions
    np.testing.assert_allclose(back.load("jaas"), store.load("jaas"), atol=1e-6)
    np.testing.assert_array_equal(back.load("jaas_mask"), store.load("jaas_mask"))
    error = np.abs(back.load("image").astype(int) - store.load("image"))
    assert error.max() <= CODEC_MAX_ERROR and error.mean() <= CODEC_MEAN_ERROR


def test_actions_of_an_export_are_jaas_not_the_native_layout(exported, tmp_path):
    _, root = exported
    (tmp_path / "export.yaml").write_text(EXPORT_MAPPING)
    result = invoke(
        main,
        "--from",
        "lerobot",
        "--mapping",
        tmp_path / "export.yaml",
        root,
        "--out",
        tmp_path / "back.zarr",
        "--actions",
        "action",
    )
    assert result.one_line_error and "needs 'action' in the layout of 'observation.native'" in result.stderr


def test_export_refuses_an_existing_out(exported, tmp_path):
    store, root = exported
    result = invoke(main, "export", store.url, "--format", "lerobot", "--out", root)
    assert result.one_line_error and "exists; pass --overwrite" in result.stderr
    assert invoke(main, "export", store.url, "--format", "lerobot", "--out", root, "--overwrite").code == 0
