"""A LeRobot data set directory as written by the lerobot package (v3.0; v2.x's per-episode files too): its
``meta/info.json``, tasks, per-episode metadata and the parquet frames, sorted by episode then frame."""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from advdex_common.errors import InputError

CAMERA_DTYPES = ("image", "video")


def is_lerobot_dir(path: Path) -> bool:
    return path.is_dir() and (path / "meta" / "info.json").is_file()


@dataclass
class LeRobotDataset:
    root: Path
    info: dict
    frames: pa.Table  # every parquet row, sorted by (episode_index, frame_index)
    tasks: dict[int, str]

    @property
    def episode_index(self) -> np.ndarray:
        return np.asarray(self.frames["episode_index"].to_numpy())

    @property
    def fps(self) -> float | None:
        return float(self.info["fps"]) if "fps" in self.info else None

    def element_names(self, column: str) -> list[str] | None:
        """The names ``info.json`` gives a list-valued column's elements (v2.0's {"motors": [...]} included)."""
        names = self.info.get("features", {}).get(column, {}).get("names")
        return names.get("motors", names) if isinstance(names, dict) else names

    def column(self, name: str, where: str) -> np.ndarray:
        """A numeric list-valued column as (rows, width) float64."""
        if name not in self.frames.column_names:
            raise InputError(f"{where}: column {name!r} is not in the data ({', '.join(self.frames.column_names)})")
        try:
            return np.asarray(self.frames[name].to_pylist(), np.float64).reshape(self.frames.num_rows, -1)
        except (TypeError, ValueError):
            raise InputError(f"{self.root}: column {name!r} is not a list of numbers of one length") from None

    def cameras(self) -> dict[str, str]:
        """Camera feature name -> ``image`` (encoded bytes in the parquet) or ``video`` (mp4 under videos/)."""
        features = self.info.get("features", {})
        return {k: f["dtype"] for k, f in features.items() if isinstance(f, dict) and f.get("dtype") in CAMERA_DTYPES}

    def video_location(self, key: str, episode: int) -> tuple[Path, float]:
        """The mp4 holding ``episode`` of video feature ``key`` and the time in it where the episode starts."""
        template = self.info.get("video_path")
        if not template:
            raise InputError(f"{self.root}/meta/info.json: feature {key!r} is a video but there is no 'video_path'")
        if "{episode_index" in template:  # v2.x: one file per episode, starting at 0
            chunk = episode // int(self.info.get("chunks_size", 1000))
            return self.root / template.format(episode_chunk=chunk, video_key=key, episode_index=episode), 0.0
        row = self.episode_rows.get(episode)
        prefix = f"videos/{key}/"
        wanted = [prefix + name for name in ("chunk_index", "file_index", "from_timestamp")]
        if row is None or any(row.get(name) is None for name in wanted):
            raise InputError(f"{self.root}/meta/episodes: episode {episode} has no {', '.join(wanted)}")
        chunk, file, start = (row[name] for name in wanted)
        return self.root / template.format(video_key=key, chunk_index=int(chunk), file_index=int(file)), float(start)

    @functools.cached_property
    def episode_rows(self) -> dict[int, dict]:
        """episode_index -> its row of meta/episodes (v3.0: where its frames and videos are)."""
        files = sorted((self.root / "meta" / "episodes").rglob("*.parquet"))
        if not files:
            raise InputError(f"{self.root}: video features need meta/episodes/*.parquet, and there is none")
        try:
            rows = [r for f in files for r in pq.read_table(f).to_pylist()]
        except (OSError, pa.ArrowException) as err:
            raise InputError(f"{self.root}/meta/episodes: not readable parquet ({err})") from None
        return {int(r["episode_index"]): r for r in rows if "episode_index" in r}


def open_lerobot(root: str) -> LeRobotDataset:
    root_path = Path(root)
    try:
        info = json.loads((root_path / "meta" / "info.json").read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise InputError(f"{root}/meta/info.json: not readable JSON ({err})") from None
    files = sorted((root_path / "data").rglob("*.parquet"))
    if not files:
        raise InputError(f"{root}: no parquet files under data/")
    try:
        table = pa.concat_tables([pq.read_table(f) for f in files], promote_options="default")
    except (OSError, pa.ArrowException) as err:
        raise InputError(f"{root}/data: not readable parquet ({' '.join(str(err).split())})") from None
    for column in ("episode_index", "frame_index"):
        if column not in table.column_names:
            raise InputError(f"{root}: parquet frames lack the {column!r} column (found {table.column_names})")
    order = np.lexsort((np.asarray(table["frame_index"].to_numpy()), np.asarray(table["episode_index"].to_numpy())))
    return LeRobotDataset(root=root_path, info=info, frames=table.take(order), tasks=_tasks(root_path))


def _tasks(root: Path) -> dict[int, str]:
    if (root / "meta" / "tasks.parquet").is_file():
        table = pq.read_table(root / "meta" / "tasks.parquet")
        text = "task" if "task" in table.column_names else next(c for c in table.column_names if c != "task_index")
        pairs = zip(table["task_index"].to_pylist(), table[text].to_pylist(), strict=True)
        return {int(i): str(t) for i, t in pairs}
    if (root / "meta" / "tasks.jsonl").is_file():
        rows = [json.loads(line) for line in (root / "meta" / "tasks.jsonl").read_text().splitlines() if line]
        return {int(r["task_index"]): str(r["task"]) for r in rows}
    return {}
