"""The camera of a LeRobot data set that becomes the store's ``data/image``: ``image`` features (encoded bytes
inside the parquet, decoded exactly) and ``video`` features (mp4 frames located by timestamp, ``jaas_map.video``).

One camera per store: with several, ``--camera NAME`` picks one (its full key, or the part after
``observation.images.``), and ``--camera none`` converts without images. A camera that cannot be read is an
error, never a store without its images.
"""

from __future__ import annotations

import numpy as np

from advdex_common.errors import InputError
from jaas_map.images import decode_image
from jaas_map.readers.lerobot_dataset import LeRobotDataset
from jaas_map.video import decode_frames

NO_CAMERA = "none"
CAMERA_PREFIX = "observation.images."


def pick_camera(dataset: LeRobotDataset, camera: str | None) -> str | None:
    """The camera feature to read, or None for none."""
    cameras = dataset.cameras()
    if camera == NO_CAMERA:
        return None
    if camera is not None:
        for key in (camera, CAMERA_PREFIX + camera):
            if key in cameras:
                return key
        found = ", ".join(cameras) or "none"
        raise InputError(f"{dataset.root}: no camera feature {camera!r} for --camera; the data set has {found}")
    if len(cameras) > 1:
        raise InputError(
            f"{dataset.root}: {len(cameras)} camera features ({', '.join(cameras)}); "
            f"pick one with --camera NAME, or --camera none"
        )
    return next(iter(cameras), None)


def camera_note(dataset: LeRobotDataset, camera: str | None) -> str:
    """The provenance note that says which camera the images are, or that the cameras were left out."""
    cameras = dataset.cameras()
    if camera is None:
        return f"LeRobot cameras not converted (--camera none): {', '.join(cameras)}"
    return f"data/image is LeRobot camera {camera} ({cameras[camera]} feature)"


def episode_images(dataset: LeRobotDataset, key: str, rows: np.ndarray, episode: int) -> np.ndarray:
    """(T, H, W, 3) uint8 frames of camera ``key`` for the sorted parquet rows ``rows`` of ``episode``."""
    if dataset.cameras()[key] == "image":
        return _stored_images(dataset, key, rows, episode)
    path, start = dataset.video_location(key, episode)
    if not path.is_file():
        raise InputError(f"{path}: the video of {key!r} for episode {episode} is missing")
    if "timestamp" in dataset.frames.column_names:
        times = np.asarray(dataset.frames["timestamp"].to_numpy(), np.float64)[rows]
    else:  # LeRobot's timestamps are frame_index / fps where the column is absent
        times = np.asarray(dataset.frames["frame_index"].to_numpy(), np.float64)[rows] / _fps(dataset)
    return decode_frames(str(path), start + times)


def _stored_images(dataset: LeRobotDataset, key: str, rows: np.ndarray, episode: int) -> np.ndarray:
    if key not in dataset.frames.column_names:
        raise InputError(f"{dataset.root}: image feature {key!r} is declared in info.json but not in the parquet")
    cells = dataset.frames[key].take(np.flatnonzero(rows)).to_pylist()
    frames = []
    for t, cell in enumerate(cells):
        data = cell.get("bytes") if isinstance(cell, dict) else cell
        frames.append(decode_image(f"{dataset.root}: {key} of episode {episode} frame {t}", data))
    if len({frame.shape for frame in frames}) > 1:
        raise InputError(f"{dataset.root}: {key} of episode {episode} has frames of different sizes")
    return np.stack(frames)


def _fps(dataset: LeRobotDataset) -> float:
    if dataset.fps is None:
        raise InputError(f"{dataset.root}/meta/info.json: no 'fps' and no 'timestamp' column to place video frames")
    return dataset.fps
