"""LeRobot v3 data set directories through a mapping file."""

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation
from tests.conftest import invoke
from tests.jaas_map.lerobot_fixture import GRIPPER_MAPPING, STATE_NAMES, gripper_jaas

from advdex_common.store import open_store
from jaas_map.cli import main


@pytest.fixture(autouse=True)
def in_tmp_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the commands name their files relative to it


def make_dataset(root, episodes=(5, 7), quat_norm=1.0):
    rng = np.random.default_rng(0)
    (root / "meta").mkdir(parents=True)
    (root / "data" / "chunk-000").mkdir(parents=True)
    info = {
        "codebase_version": "v3.0",
        "fps": 15,
        "features": {"observation.state": {"dtype": "float32", "shape": [8], "names": STATE_NAMES}},
    }
    (root / "meta" / "info.json").write_text(json.dumps(info))
    pq.write_table(
        pa.table({"task_index": [0, 1], "task": ["push the cube", "open the drawer"]}), root / "meta" / "tasks.parquet"
    )
    rows, states = {"episode_index": [], "frame_index": [], "task_index": [], "observation.state": []}, []
    for e, length in enumerate(episodes):
        quat = Rotation.random(length, random_state=e).as_quat() * quat_norm
        state = np.column_stack([rng.normal(size=(length, 3)) * 0.1, quat, rng.uniform(0, 80, length)])
        states.append(state)
        for t in reversed(range(length)):  # frames out of order: the reader sorts them
            rows["episode_index"].append(e)
            rows["frame_index"].append(t)
            rows["task_index"].append(e % 2)
            rows["observation.state"].append(state[t].astype(np.float32).tolist())
    pq.write_table(pa.table(rows), root / "data" / "chunk-000" / "file-000.parquet")
    return states


def test_lerobot_directory(tmp_path):
    states = make_dataset(tmp_path / "ds")
    (tmp_path / "map.yaml").write_text(GRIPPER_MAPPING)
    result = invoke(main, "--from", "lerobot", "--mapping", "map.yaml", "ds", "--out", "ds.zarr")
    assert result.code == 0, result.stderr
    out = result.stdout.strip()
    store = open_store(str(tmp_path / out))
    assert store.n_episodes == 2 and store.n_frames == 12 and store.fps == 15
    assert store.tasks == ["push the cube", "open the drawer"]
    expected = gripper_jaas(states[1].astype(np.float32))
    np.testing.assert_allclose(store.load("jaas")[5:12], expected, atol=1e-5)


def test_lerobot_mapping_errors(tmp_path):
    make_dataset(tmp_path / "ds", quat_norm=3.0)
    (tmp_path / "map.yaml").write_text(GRIPPER_MAPPING)
    result = invoke(main, "--from", "lerobot", "--mapping", "map.yaml", "ds", "--out", "o.zarr")
    assert result.code == 2 and "quaternion at frame 0 has norm 3.0000" in result.stderr
    (tmp_path / "bad.yaml").write_text(GRIPPER_MAPPING.replace("width: gripper_mm", "finger: gripper_mm"))
    result = invoke(main, "--from", "lerobot", "--mapping", "bad.yaml", "ds", "--out", "o.zarr")
    assert result.code == 2 and "unknown joints ['finger']" in result.stderr
    result = invoke(main, "--from", "lerobot", "ds", "--out", "o.zarr")
    assert result.code == 2 and "--mapping" in result.stderr
    assert not (tmp_path / "o.zarr").exists()
