"""What the LeRobot tests share: the committed data set written by lerobot (data/make_lerobot_dataset.py), the
mapping of its gripper state, and what that mapping makes of a state row, computed independently of the reader."""

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from tests.jaas_map.data.make_lerobot_dataset import NAMES, expected_lerobot_frames

from advdex_common.embodiments import get_embodiment

FIXTURE = Path(__file__).parent / "data" / "lerobot_dataset"
STATE_NAMES = NAMES  # x, y, z, qx, qy, qz, qw, gripper_mm
GRIPPER_MAPPING = """
embodiment: gripper
hands:
  right:
    column: observation.state
    wrist_position: [x, y, z]
    wrist_rotation: [qx, qy, qz, qw]
    rotation_form: quat_xyzw
    joints: {width: gripper_mm}
    scale: {width: 0.001}
"""


def expected(key: str) -> np.ndarray:
    """Every frame's ``state``, ``action``, ``top`` or ``wrist`` as lerobot was handed them, episodes in order."""
    return np.concatenate([episode[key] for episode in expected_lerobot_frames()])


def gripper_jaas(rows: np.ndarray) -> np.ndarray:
    """The JAAS vectors of (T, 8) rows [xyz, quaternion xyzw, jaw mm] as the right hand of a gripper."""
    rows = rows.astype(np.float64)
    native = np.column_stack([rows[:, :3], Rotation.from_quat(rows[:, 3:7]).as_rotvec(), rows[:, 7] * 0.001])
    jaas, _ = get_embodiment("gripper").to_jaas(np.concatenate([native, np.zeros_like(native)], 1), ("right",))
    return jaas
