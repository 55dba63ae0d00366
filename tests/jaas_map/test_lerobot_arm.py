"""``--from lerobot --urdf ARM.urdf --ee-link NAME``: an arm that records joint angles (in degrees, as SO-100
data sets do) mapped to its wrist pose by the URDF's forward kinematics, checked against the FK worked by hand."""

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation
from tests.conftest import invoke

from advdex_common.store import open_store
from jaas_map.cli import main
from jaas_map.convert import ConvertOptions, convert

URDF = str(Path(__file__).parent / "data" / "two_link_arm.urdf")
MAPPING = """
embodiment: gripper
hands:
  right:
    column: observation.state
    arm_joints: {shoulder: shoulder_pan.pos, elbow: elbow_flex.pos}
    joints: {width: gripper.pos}
    scale: {shoulder: 0.017453292519943295, elbow: 0.017453292519943295, width: 0.001}
"""
NAMES = ["shoulder_pan.pos", "elbow_flex.pos", "gripper.pos"]


def hand_fk(shoulder: np.ndarray, elbow: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tool position and rotation of two_link_arm.urdf: Rz(q1) [(0.2, 0, 0) + Ry(q2) (0.1, 0, 0)] + (0, 0, 0.1)."""
    reach = 0.2 + 0.1 * np.cos(elbow)
    position = np.column_stack([np.cos(shoulder) * reach, np.sin(shoulder) * reach, 0.1 - 0.1 * np.sin(elbow)])
    c1, s1, c2, s2 = np.cos(shoulder), np.sin(shoulder), np.cos(elbow), np.sin(elbow)
    zero, one = np.zeros_like(elbow), np.ones_like(elbow)
    rz = np.stack([[c1, -s1, zero], [s1, c1, zero], [zero, zero, one]]).transpose(2, 0, 1)
    ry = np.stack([[c2, zero, s2], [zero, one, zero], [-s2, zero, c2]]).transpose(2, 0, 1)
    return position, rz @ ry


def arm_dataset(root: Path, degrees: np.ndarray) -> None:
    (root / "meta").mkdir(parents=True)
    (root / "data" / "chunk-000").mkdir(parents=True)
    info = {
        "codebase_version": "v3.0",
        "fps": 30,
        "features": {"observation.state": {"dtype": "float32", "shape": [3], "names": NAMES}},
    }
    (root / "meta" / "info.json").write_text(json.dumps(info))
    frames = len(degrees)
    pq.write_table(
        pa.table(
            {
                "episode_index": [0] * frames,
                "frame_index": list(range(frames)),
                "observation.state": degrees.astype(np.float32).tolist(),
            }
        ),
        root / "data" / "chunk-000" / "file-000.parquet",
    )


@pytest.fixture
def arm(tmp_path):
    degrees = np.column_stack([np.linspace(-120, 150, 6), np.linspace(80, -60, 6), np.linspace(0, 40, 6)])
    arm_dataset(tmp_path / "arm", degrees)
    (tmp_path / "map.yaml").write_text(MAPPING)
    return tmp_path, np.radians(degrees.astype(np.float32).astype(np.float64))


def test_joint_angles_become_the_wrist_pose_by_forward_kinematics(arm):
    tmp_path, radians = arm
    options = ConvertOptions("lerobot", mapping=str(tmp_path / "map.yaml"), urdf=URDF, ee_link="tool")
    store = open_store(convert([str(tmp_path / "arm")], str(tmp_path / "s.zarr"), options))
    native = store.load("native").astype(np.float64)
    position, rotation = hand_fk(radians[:, 0], radians[:, 1])
    np.testing.assert_allclose(native[:, :3], position, atol=1e-6)
    np.testing.assert_allclose(Rotation.from_rotvec(native[:, 3:6]).as_matrix(), rotation, atol=1e-6)
    np.testing.assert_allclose(native[:, 6], np.degrees(radians[:, 2]) * 0.001, atol=1e-6)


@pytest.mark.parametrize(
    ("mapping", "args", "message"),
    [
        (MAPPING, (), "arm_joints need --urdf"),
        (MAPPING, ("--ee-link", "gripper"), "no link 'gripper' for --ee-link; the links are base, upper_arm"),
        (
            MAPPING.replace("elbow: elbow", "wrist_roll: elbow"),
            ("--ee-link", "tool"),
            "has joints shoulder, elbow; unknown ['wrist_roll'], not mapped ['elbow']",
        ),
        (MAPPING, ("--ee-link", "tool", "--urdf", "missing.urdf"), "missing.urdf: cannot read the URDF"),
    ],
)
def test_arm_mapping_errors(arm, mapping, args, message):
    tmp_path, _ = arm
    (tmp_path / "map.yaml").write_text(mapping)
    urdf = () if not args or "--urdf" in args else ("--urdf", URDF)
    result = invoke(
        main,
        "--from",
        "lerobot",
        "--mapping",
        tmp_path / "map.yaml",
        tmp_path / "arm",
        "--out",
        tmp_path / "s.zarr",
        *urdf,
        *args,
    )
    assert result.one_line_error and message in result.stderr, result.stderr
    assert not (tmp_path / "s.zarr").exists()
