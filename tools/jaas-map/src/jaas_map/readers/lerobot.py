"""LeRobot data set directories (``meta/info.json`` + parquet frames), read through a mapping file
(``lerobot_mapping``): states, optionally the recorded ``action`` column, and one camera (``lerobot_cameras``).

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

An arm that records joint angles gives ``arm_joints: {URDF joint: element}`` instead of the wrist pose.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from advdex_common import jaas
from advdex_common.errors import InputError
from jaas_map.readers.arm_kinematics import ArmChain
from jaas_map.readers.lerobot_cameras import camera_note, episode_images, pick_camera
from jaas_map.readers.lerobot_dataset import LeRobotDataset, open_lerobot
from jaas_map.readers.lerobot_mapping import (
    ROTATION_FORMS,
    LeRobotMapping,
    element_indices,
    load_mapping,
    wrist_axis_angle,
)
from jaas_map.readers.native import check_native
from jaas_map.readers.source import SourceEpisode

ACTION_COLUMN = "action"


@dataclass(frozen=True)
class LeRobotOptions:
    mapping: str
    camera: str | None = None  # a camera feature, "none", or None: the only one there is
    actions: str = "next_state"  # next_state | action (the data set's ``action`` column)
    urdf: str | None = None
    ee_link: str | None = None


def read_lerobot(root: str, options: LeRobotOptions) -> Iterator[SourceEpisode]:
    """The episodes of a LeRobot data set directory, in episode order, one at a time (an episode's decoded frames
    are held only while it is converted)."""
    mapping = load_mapping(options.mapping)
    arm = _arm_chain(mapping, options)
    dataset = open_lerobot(root)
    camera = pick_camera(dataset, options.camera)
    notes = (camera_note(dataset, camera),) if dataset.cameras() else ()
    state = _native(dataset, mapping, arm, None)
    action = _native(dataset, mapping, arm, ACTION_COLUMN) if options.actions == "action" else None
    episodes = dataset.episode_index
    task_index = (
        np.asarray(dataset.frames["task_index"].to_numpy()) if "task_index" in dataset.frames.column_names else None
    )
    for e in np.unique(episodes):
        rows = episodes == e
        task = dataset.tasks.get(int(task_index[rows][0])) if task_index is not None else None
        yield SourceEpisode(
            path=f"{root}#episode={int(e)}",
            embodiment=mapping.hand,
            native=_checked(f"{root} episode {int(e)}", state[rows], mapping),
            hands=tuple(s for s in jaas.HANDS if s in mapping.hands),
            instruction=task,
            task=task,
            fps=dataset.fps,
            image=episode_images(dataset, camera, rows, int(e)) if camera else None,
            action=None if action is None else _checked(f"{root} episode {int(e)} action", action[rows], mapping),
            notes=notes,
        )


def _arm_chain(mapping: LeRobotMapping, options: LeRobotOptions) -> ArmChain | None:
    if not mapping.uses_arm_joints():
        if options.urdf:
            raise InputError(f"{mapping.path}: --urdf is given but no hand of the mapping names arm_joints")
        return None
    if not (options.urdf and options.ee_link):
        raise InputError(f"{mapping.path}: arm_joints need --urdf ARM.urdf and --ee-link NAME (the wrist link)")
    return ArmChain(options.urdf, options.ee_link)


def _native(dataset: LeRobotDataset, mapping: LeRobotMapping, arm: ArmChain | None, column: str | None) -> np.ndarray:
    """(rows, 2D) native vectors of every row, [right, left], from each hand's mapped column, or from ``column``
    (the ``action`` column) read in the same layout as the mapped state column."""
    hand = mapping.hand
    native = np.zeros((dataset.frames.num_rows, 2 * hand.native_dim))
    for k, side in enumerate(jaas.HANDS):
        if side not in mapping.hands:
            continue
        entry = mapping.hands[side]
        where = f"{mapping.path}: hands.{side}"
        names = dataset.element_names(entry["column"])
        values = dataset.column(entry["column"], f"{where}.column")
        if column is not None:
            values = _same_layout(dataset, column, values.shape[1], names, entry["column"])
        elements = _Elements(where, values, names, entry.get("scale", {}))
        if "arm_joints" in entry:
            position, rotation = _arm_wrist(where, arm, entry["arm_joints"], elements)
        else:
            form = entry.get("rotation_form", "axis_angle")
            position, rotation = elements(entry["wrist_position"]), elements(entry["wrist_rotation"])
            if position.shape[1] != 3 or rotation.shape[1] != ROTATION_FORMS[form]:
                raise InputError(f"{where}: wrist_position needs 3 elements and {form} {ROTATION_FORMS[form]}")
            rotation = wrist_axis_angle(f"{where} ({column or entry['column']})", rotation, form)
        joints = [elements(entry["joints"][j], j)[:, 0] for j in hand.joint_names]
        native[:, k * hand.native_dim : (k + 1) * hand.native_dim] = np.column_stack([position, rotation, *joints])
    return native


@dataclass(frozen=True)
class _Elements:
    """Picks mapped elements of one column (indices or names), times the mapping's ``scale`` of a named one."""

    where: str
    values: np.ndarray
    names: list[str] | None
    scale: dict

    def __call__(self, spec, name: str | None = None) -> np.ndarray:
        picked = self.values[:, element_indices(self.where, spec, self.names, self.values.shape[1])]
        return picked * float(self.scale.get(name, 1.0))


def _arm_wrist(where: str, arm: ArmChain, arm_joints: dict, elements: _Elements) -> tuple[np.ndarray, np.ndarray]:
    unknown = sorted(set(arm_joints) - set(arm.joint_names))
    missing = [j for j in arm.joint_names if j not in arm_joints]
    if unknown or missing:
        raise InputError(
            f"{where}.arm_joints: the chain of {arm.urdf} to the end effector has joints "
            f"{', '.join(arm.joint_names)}; unknown {unknown}, not mapped {missing}"
        )
    angles = np.column_stack([elements(arm_joints[j], j)[:, 0] for j in arm.joint_names])
    return arm.wrist_pose(angles)


def _same_layout(dataset: LeRobotDataset, column: str, width: int, names: list[str] | None, state: str) -> np.ndarray:
    """The ``action`` column, which must have the mapped state column's elements (as LeRobot robots record it)."""
    values = dataset.column(column, f"{dataset.root}: --actions action")
    action_names = dataset.element_names(column)
    if values.shape[1] != width or (names and action_names and list(names) != list(action_names)):
        raise InputError(
            f"{dataset.root}: --actions action needs {column!r} in the layout of {state!r} "
            f"({width} elements {names}), got {values.shape[1]} {action_names}"
        )
    return values


def _checked(where: str, native: np.ndarray, mapping: LeRobotMapping) -> np.ndarray:
    hand = mapping.hand
    for k, side in enumerate(jaas.HANDS):
        if side in mapping.hands:
            check_native(where, f"hands.{side}", native[:, k * hand.native_dim : (k + 1) * hand.native_dim], hand, None)
    return native
