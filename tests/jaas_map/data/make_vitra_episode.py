"""Writes vitra_episode.npy: a 5-frame VITRA-format episode built from the keys VITRA documents (data/data.md of
microsoft/VITRA), with joints_worldspace from the mean-shape chain. Run from the repository root:
``PYTHONPATH=. uv run python tests/jaas_map/data/make_vitra_episode.py``."""

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from tests.jaas_map.hand_oracle import vitra_keypoints

FRAMES = 5


def hand(rng: np.random.Generator, kept: list[int], side: str) -> dict:
    orient = Rotation.random(FRAMES, random_state=rng.integers(1 << 30)).as_matrix()
    pose = Rotation.from_rotvec(rng.normal(0, 0.4, (FRAMES * 15, 3))).as_matrix().reshape(FRAMES, 15, 3, 3)
    transl = rng.normal(0, 0.2, (FRAMES, 3)) + [0.0, 0.0, 0.5]
    joints = vitra_keypoints(orient, pose, transl, side)
    lost = np.asarray(kept) == 0
    orient[lost], pose[lost], joints[lost] = 0.0, 0.0, 0.0  # what a lost hand leaves: placeholders
    return {
        "beta": rng.normal(0, 1, 10),
        "global_orient_worldspace": orient,
        "global_orient_camspace": orient,
        "hand_pose": pose,
        "transl_worldspace": transl,
        "transl_camspace": transl,
        "kept_frames": kept,
        "joints_worldspace": joints,
        "joints_camspace": joints,
    }


def episode() -> dict:
    rng = np.random.default_rng(20)
    return {
        "video_name": "fixture",
        "video_decode_frame": list(range(10, 10 + FRAMES)),
        "anno_type": "right",
        "extrinsics": np.broadcast_to(np.eye(4), (FRAMES, 4, 4)).copy(),
        "intrinsics": np.eye(3),
        "avg_speed": 0.01,
        "total_rotvec_degree": 1.0,
        "total_transl_dist": 0.1,
        "text": {"right": [("Pick up the cup.", (0, 4))], "left": [("Hold the lid.", (1, 3))]},
        "text_rephrase": {"right": [(["Grab the cup."], (0, 4))], "left": []},
        "right": hand(rng, [1, 1, 0, 1, 1], "right"),
        "left": hand(rng, [0, 1, 1, 1, 0], "left"),
    }


if __name__ == "__main__":
    np.save(Path(__file__).with_name("vitra_episode.npy"), episode(), allow_pickle=True)
