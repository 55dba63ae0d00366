"""LeRobot v3 data set directories (``meta/info.json`` + parquet frames), read through a mapping file.

The mapping file (YAML) names the embodiment and, per hand, which elements of which list-valued column are its
native wrist pose and joints (by index, or by the names ``info.json`` gives the column's elements)::

    embodiment: gripper            # dexh13 | gripper | hand:FILE
    hands:
      right:
        column: observation.state
        wrist_position: [0, 1, 2]
        wrist_rotation: [3, 4, 5]
        rotation_form: axis_angle  # axis_angle | quat_wxyz | quat_xyzw | euler_xyz (intrinsic) | rpy (URDF)
        joints: {width: 6}
        scale: {width: 0.001}      # optional unit factors to metres / radians

The state columns are read (the JAAS store's actions are the next frames' states). Video features are not
decoded: the store gets no images from a LeRobot data set.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments import MappedHand, get_embodiment
from advdex_common.errors import InputError
from jaas_map.readers.native import check_native
from jaas_map.readers.source import SourceEpisode

ROTATION_FORMS = {"axis_angle": 3, "quat_wxyz": 4, "quat_xyzw": 4, "euler_xyz": 3, "rpy": 3}


def is_lerobot_dir(path: Path) -> bool:
    return path.is_dir() and (path / "meta" / "info.json").is_file()


def _indices(where: str, spec, names: list[str] | None, width: int) -> list[int]:
    spec = spec if isinstance(spec, list) else [spec]
    out = []
    for item in spec:
        if isinstance(item, str):
            if not names or item not in names:
                raise InputError(f"{where}: element {item!r} is not among the column's names {names}")
            item = names.index(item)
        if not isinstance(item, int) or not 0 <= item < width:
            raise InputError(f"{where}: index {item!r} is outside the column's {width} elements")
        out.append(item)
    return out


def _wrist_axis_angle(where: str, values: np.ndarray, form: str) -> np.ndarray:
    """A wrist rotation column in any of ROTATION_FORMS -> axis-angle (T, 3)."""
    if form in ("quat_wxyz", "quat_xyzw"):
        norms = np.linalg.norm(values, axis=1)
        bad = np.abs(norms - 1) > 1e-2
        if bad.any():
            k = int(np.argmax(bad))
            raise InputError(f"{where}: wrist quaternion at frame {k} has norm {norms[k]:.4f}, expected unit norm")
        return Rotation.from_quat(values, scalar_first=form == "quat_wxyz").as_rotvec()
    if form in ("euler_xyz", "rpy"):  # scipy: uppercase = intrinsic, lowercase = extrinsic (URDF rpy)
        return Rotation.from_euler("XYZ" if form == "euler_xyz" else "xyz", values).as_rotvec()
    return values


def _load_mapping(path: str) -> tuple[MappedHand, dict]:
    try:
        spec = yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: LeRobot mapping file not found") from None
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({' '.join(str(err).split())})") from None
    if not isinstance(spec, dict) or "embodiment" not in spec or not isinstance(spec.get("hands"), dict):
        raise InputError(f"{path}: expected keys 'embodiment' and 'hands' (see docs/jaas-map.md, LeRobot)")
    hand = get_embodiment(str(spec["embodiment"]))
    if not isinstance(hand, MappedHand):
        raise InputError(f"{path}: LeRobot import maps robot embodiments (dexh13, gripper, hand:FILE), got {hand.name}")
    for side, entry in spec["hands"].items():
        where = f"{path}: hands.{side}"
        if side not in jaas.HANDS:
            raise InputError(f"{where}: unknown hand {side!r}, expected right or left")
        missing = [k for k in ("column", "wrist_position", "wrist_rotation", "joints") if k not in (entry or {})]
        if missing:
            raise InputError(f"{where}: missing {missing}")
        unknown = sorted(set(entry["joints"]) - set(hand.joint_names))
        if unknown:
            raise InputError(f"{where}: unknown joints {unknown}; {hand.name} has {', '.join(hand.joint_names)}")
        absent = sorted(set(hand.joint_names) - set(entry["joints"]))
        if absent:
            raise InputError(f"{where}: joints {absent} of {hand.name} are not mapped to any column element")
        form = entry.get("rotation_form", "axis_angle")
        if form not in ROTATION_FORMS:
            raise InputError(f"{where}: rotation_form {form!r}, expected one of {', '.join(ROTATION_FORMS)}")
    return hand, spec


def _tasks(root: Path) -> dict[int, str]:
    import pyarrow.parquet as pq

    if (root / "meta" / "tasks.parquet").is_file():
        table = pq.read_table(root / "meta" / "tasks.parquet")
        text = "task" if "task" in table.column_names else next(c for c in table.column_names if c != "task_index")
        pairs = zip(table["task_index"].to_pylist(), table[text].to_pylist(), strict=True)
        return {int(i): str(t) for i, t in pairs}
    if (root / "meta" / "tasks.jsonl").is_file():
        rows = [json.loads(line) for line in (root / "meta" / "tasks.jsonl").read_text().splitlines() if line]
        return {int(r["task_index"]): str(r["task"]) for r in rows}
    return {}


def read_lerobot(root: str, mapping_path: str) -> list[SourceEpisode]:
    """All episodes of a LeRobot data set directory, in episode order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    hand, spec = _load_mapping(mapping_path)
    root_path = Path(root)
    try:
        info = json.loads((root_path / "meta" / "info.json").read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise InputError(f"{root}/meta/info.json: not readable JSON ({err})") from None
    files = sorted((root_path / "data").rglob("*.parquet"))
    if not files:
        raise InputError(f"{root}: no parquet files under data/")
    table = pa.concat_tables([pq.read_table(f) for f in files])
    for column in ("episode_index", "frame_index"):
        if column not in table.column_names:
            raise InputError(f"{root}: parquet frames lack the {column!r} column (found {table.column_names})")
    episodes = np.asarray(table["episode_index"].to_numpy())
    order = np.lexsort((np.asarray(table["frame_index"].to_numpy()), episodes))
    tasks = _tasks(root_path)
    columns = {}
    for side, entry in spec["hands"].items():
        name = entry["column"]
        if name not in table.column_names:
            raise InputError(f"{mapping_path}: hands.{side}.column {name!r} is not in the data ({table.column_names})")
        if name not in columns:
            columns[name] = np.asarray(table[name].to_pylist(), np.float64)[order]
    episodes = episodes[order]
    task_index = np.asarray(table["task_index"].to_numpy())[order] if "task_index" in table.column_names else None
    out = []
    for e in np.unique(episodes):
        rows = episodes == e
        native = np.zeros((int(rows.sum()), 2 * hand.native_dim))
        for k, side in enumerate(jaas.HANDS):
            if side not in spec["hands"]:
                continue
            entry = spec["hands"][side]
            where = f"{root} episode {int(e)} hands.{side}"
            values = columns[entry["column"]][rows]
            names = info.get("features", {}).get(entry["column"], {}).get("names")
            names = names.get("motors", names) if isinstance(names, dict) else names
            form = entry.get("rotation_form", "axis_angle")
            position = values[:, _indices(where, entry["wrist_position"], names, values.shape[1])]
            rotation = values[:, _indices(where, entry["wrist_rotation"], names, values.shape[1])]
            if position.shape[1] != 3 or rotation.shape[1] != ROTATION_FORMS[form]:
                raise InputError(f"{where}: wrist_position needs 3 elements and {form} {ROTATION_FORMS[form]}")
            joints = [
                values[:, _indices(where, entry["joints"][j], names, values.shape[1])[0]]
                * float(entry.get("scale", {}).get(j, 1.0))
                for j in hand.joint_names
            ]
            qpos = np.column_stack([position, _wrist_axis_angle(where, rotation, form), *joints])
            native[:, k * hand.native_dim : (k + 1) * hand.native_dim] = check_native(
                where, entry["column"], qpos, hand, None
            )
        task = tasks.get(int(task_index[rows][0])) if task_index is not None else None
        out.append(
            SourceEpisode(
                path=f"{root}#episode={int(e)}",
                embodiment=hand,
                native=native,
                hands=tuple(s for s in jaas.HANDS if s in spec["hands"]),
                instruction=task,
                task=task,
                fps=float(info["fps"]) if "fps" in info else None,
            )  # fmt: skip
        )
    return out
