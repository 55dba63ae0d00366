"""The mapping file of ``--from lerobot``: which elements of which column are a hand's native wrist pose and joints.

Per hand, the wrist is given either as a pose (``wrist_position`` + ``wrist_rotation``) or, for arms that record
only joint angles, as ``arm_joints`` (URDF joint name -> column element), turned into the end-effector pose by the
forward kinematics of ``--urdf`` (``arm_kinematics``). Elements are indices or the names ``info.json`` gives the
column's elements; ``scale`` multiplies an element (a native joint or an arm joint, by name) into metres / radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments import MappedHand, get_embodiment
from advdex_common.errors import InputError

ROTATION_FORMS = {"axis_angle": 3, "quat_wxyz": 4, "quat_xyzw": 4, "euler_xyz": 3, "rpy": 3}
WRIST_POSE_KEYS = ("wrist_position", "wrist_rotation")


@dataclass(frozen=True)
class LeRobotMapping:
    path: str
    hand: MappedHand
    hands: dict  # side -> the file's entry for that hand

    def uses_arm_joints(self) -> bool:
        return any("arm_joints" in entry for entry in self.hands.values())


def load_mapping(path: str) -> LeRobotMapping:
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
        _check_hand(f"{path}: hands.{side}", side, entry or {}, hand)
    return LeRobotMapping(path=path, hand=hand, hands=spec["hands"])


def _check_hand(where: str, side: str, entry: dict, hand: MappedHand) -> None:
    if side not in jaas.HANDS:
        raise InputError(f"{where}: unknown hand {side!r}, expected right or left")
    wrist = ("arm_joints",) if "arm_joints" in entry else WRIST_POSE_KEYS
    missing = [k for k in ("column", *wrist, "joints") if k not in entry]
    if missing:
        raise InputError(f"{where}: missing {missing} (a wrist pose, or arm_joints with --urdf)")
    if "arm_joints" in entry and not isinstance(entry["arm_joints"], dict):
        raise InputError(f"{where}: arm_joints must map URDF joint names to column elements")
    unknown = sorted(set(entry["joints"]) - set(hand.joint_names))
    if unknown:
        raise InputError(f"{where}: unknown joints {unknown}; {hand.name} has {', '.join(hand.joint_names)}")
    absent = sorted(set(hand.joint_names) - set(entry["joints"]))
    if absent:
        raise InputError(f"{where}: joints {absent} of {hand.name} are not mapped to any column element")
    form = entry.get("rotation_form", "axis_angle")
    if form not in ROTATION_FORMS:
        raise InputError(f"{where}: rotation_form {form!r}, expected one of {', '.join(ROTATION_FORMS)}")


def element_indices(where: str, spec, names: list[str] | None, width: int) -> list[int]:
    """Column element positions of ``spec`` (an index, a name, or a list of them)."""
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


def wrist_axis_angle(where: str, values: np.ndarray, form: str) -> np.ndarray:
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
