"""``jaas-map export --format lerobot``: a store as a LeRobot v3.0 data set directory.

The layout is the one lerobot 0.7.1 writes (``lerobot.datasets.utils``): ``meta/info.json``,
``meta/tasks.parquet`` (task strings as the pandas index), ``meta/episodes/chunk-000/file-000.parquet`` (where each
episode's rows and video frames are), ``meta/stats.json``, ``data/chunk-000/file-000.parquet`` (one row a frame)
and, for a store with images, ``videos/observation.images.camera/chunk-000/file-000.mp4`` (every episode's frames
one after another; an episode's ``from_timestamp`` is its first frame's time in the file). One data file and one
video file hold everything: this writer does not split at LeRobot's file-size limits.

State and action are the JAAS vectors (``observation.state`` = ``data/jaas``, ``action`` = ``store.actions()``, both
named by JAAS slot) with their masks; ``observation.native`` is the embodiment's native vector, which the
``--from lerobot`` mapping reads back. The instruction of an episode is its LeRobot task.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from advdex_common import jaas
from advdex_common.embodiments import get_embodiment
from advdex_common.errors import InputError
from advdex_common.store import JaasStore
from jaas_map.export.target import built_in_place_of
from jaas_map.video import ENCODER_INFO, Mp4Writer

CODEBASE_VERSION = "v3.0"
CAMERA = "observation.images.camera"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
LEROBOT_DEFAULTS = {"chunks_size": 1000, "data_files_size_in_mb": 100, "video_files_size_in_mb": 200}
INDEX_FEATURES = {
    "timestamp": "float32",
    "frame_index": "int64",
    "episode_index": "int64",
    "index": "int64",
    "task_index": "int64",
}
# the pandas metadata lerobot's ``tasks.to_parquet`` writes: ``pd.read_parquet`` gives the task strings as index
TASKS_PANDAS = {
    "index_columns": ["task"],
    "column_indexes": [
        {
            "name": None,
            "field_name": None,
            "pandas_type": "unicode",
            "numpy_type": "object",
            "metadata": {"encoding": "UTF-8"},
        }
    ],
    "columns": [
        {
            "name": "task_index",
            "field_name": "task_index",
            "pandas_type": "int64",
            "numpy_type": "int64",
            "metadata": None,
        },
        {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
    ],
    "attributes": {},
    "creator": {"library": "pyarrow", "version": pa.__version__},
}


def export_lerobot(store: JaasStore, out: str, overwrite: bool = False) -> str:
    """Write ``store`` as a LeRobot v3.0 data set directory at ``out``; returns ``out``."""
    if store.n_frames == 0:
        raise InputError(f"{store.url}: the store has no frame to export")
    fps = float(store.fps)
    with built_in_place_of(out, overwrite, zip_ok=False) as build:
        root = Path(build.path)
        columns, features = _frame_columns(store, fps)
        if store.has_images:
            features[CAMERA] = _write_video(store, root, fps)
        _write_parquet(root / DATA_PATH.format(chunk_index=0, file_index=0), columns)
        tasks = list(dict.fromkeys(store.instructions))
        _write_tasks(root, tasks)
        _write_episodes(root, store, tasks, fps)
        stats = {name: _stats(columns[name]) for name, f in features.items() if f["dtype"] == "float32"}
        (root / "meta" / "stats.json").write_text(json.dumps(stats, indent=2))
        info = {
            "codebase_version": CODEBASE_VERSION,
            "robot_type": store.embodiment,
            "total_episodes": store.n_episodes,
            "total_frames": store.n_frames,
            "total_tasks": len(tasks),
            **LEROBOT_DEFAULTS,
            "fps": int(fps) if fps.is_integer() else fps,
            "splits": {"train": f"0:{store.n_episodes}"},
            "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if store.has_images else None,
            "features": features,
        }
        (root / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    return out


def _frame_columns(store: JaasStore, fps: float) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
    """Every per-frame column of the data parquet and its info.json feature."""
    slot_names = list(jaas.SLOT_NAMES)
    action, action_mask = store.actions()
    episode = np.repeat(np.arange(store.n_episodes), np.diff(store.episode_ends, prepend=0))
    frame_index = np.arange(store.n_frames) - np.concatenate([[0], store.episode_ends[:-1]])[episode]
    task_index = {text: k for k, text in enumerate(dict.fromkeys(store.instructions))}
    episode_task = np.array([task_index[text] for text in store.instructions], np.int64)
    columns = {
        "observation.state": (store.load("jaas").astype(np.float32), slot_names),
        "observation.state_mask": (store.load("jaas_mask").astype(bool), slot_names),
        "action": (np.asarray(action, np.float32), slot_names),
        "action_mask": (np.asarray(action_mask, bool), slot_names),
        "observation.native": (store.load("native").astype(np.float32), _native_names(store)),
    }
    for name, array in (("observation.tactile", "tactile"), ("observation.object_pose", "object_pose")):
        if getattr(store.arrays, array) is not None:
            columns[name] = (store.load(array).astype(np.float32), None)
    features = {
        name: {"dtype": "bool" if values.dtype == bool else "float32", "shape": [values.shape[1]], "names": names}
        for name, (values, names) in columns.items()
    }
    out = {name: values for name, (values, _) in columns.items()}
    out.update(
        {
            "timestamp": (frame_index / fps).astype(np.float32),
            "frame_index": frame_index,
            "episode_index": episode,
            "index": np.arange(store.n_frames),
            "task_index": episode_task[episode],
        }
    )
    features.update({name: {"dtype": dtype, "shape": [1], "names": None} for name, dtype in INDEX_FEATURES.items()})
    return out, features


def _native_names(store: JaasStore) -> list[str] | None:
    """``right.<name>``, ``left.<name>`` of the embodiment's native layout, where the embodiment can be loaded."""
    try:
        names = getattr(get_embodiment(store.embodiment), "native_names", None)
    except InputError:  # a mixed store, or a hand:FILE whose file is gone
        return None
    return [f"{side}.{name}" for side in jaas.HANDS for name in names] if names else None


def _write_video(store: JaasStore, root: Path, fps: float) -> dict:
    """All episodes' frames into one mp4, in frame order; its info.json feature."""
    _, height, width, channels = store.arrays.image.shape
    path = root / VIDEO_PATH.format(video_key=CAMERA, chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True)
    writer = Mp4Writer(str(path), height, width, fps)
    for e in range(store.n_episodes):
        writer.write(store.arrays.image[store.episode_slice(e)])
    writer.close()
    info = {
        "video.height": height,
        "video.width": width,
        **ENCODER_INFO,
        "video.fps": fps,
        "video.channels": channels,
        "has_audio": False,
        "is_depth_map": False,
    }
    return {
        "dtype": "video",
        "shape": [height, width, channels],
        "names": ["height", "width", "channels"],
        "info": info,
    }


def _write_parquet(path: Path, columns: dict[str, np.ndarray | list]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table({name: _arrow(values) for name, values in columns.items()}), path)


def _arrow(values: np.ndarray | list) -> pa.Array:
    if isinstance(values, np.ndarray) and values.ndim == 2:  # a vector per frame: LeRobot's fixed-length list
        return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), values.shape[1])
    return pa.array(values)


def _write_tasks(root: Path, tasks: list[str]) -> None:
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())})
    table = table.replace_schema_metadata({"pandas": json.dumps(TASKS_PANDAS)})
    (root / "meta").mkdir(exist_ok=True)
    pq.write_table(table, root / "meta" / "tasks.parquet")


def _write_episodes(root: Path, store: JaasStore, tasks: list[str], fps: float) -> None:
    ends = store.episode_ends.astype(np.int64)
    starts = np.concatenate([[0], ends[:-1]])
    n = store.n_episodes
    zeros = [0] * n
    columns = {
        "episode_index": list(range(n)),
        "tasks": [[text] for text in store.instructions],
        "length": (ends - starts).tolist(),
        "data/chunk_index": zeros,
        "data/file_index": zeros,
        "dataset_from_index": starts.tolist(),
        "dataset_to_index": ends.tolist(),
    }
    if store.has_images:
        prefix = f"videos/{CAMERA}/"
        columns.update(
            {
                prefix + "chunk_index": zeros,
                prefix + "file_index": zeros,
                prefix + "from_timestamp": (starts / fps).tolist(),
                prefix + "to_timestamp": (ends / fps).tolist(),
            }
        )
    columns.update({"meta/episodes/chunk_index": zeros, "meta/episodes/file_index": zeros})
    _write_parquet(root / EPISODES_PATH, columns)


def _stats(values: np.ndarray) -> dict[str, list]:
    """LeRobot's per-feature statistics (``meta/stats.json``) over every frame."""
    values = values.astype(np.float64)
    return {
        "min": values.min(0).tolist(),
        "max": values.max(0).tolist(),
        "mean": values.mean(0).tolist(),
        "std": values.std(0).tolist(),
        "count": [len(values)],
    }
