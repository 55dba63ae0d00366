"""Robot hands and grippers described by a mapping file (``--from hand:FILE``; DexH13 and gripper ship as such).

Per native joint the file names its limits and the JAAS slots it drives: ``slot = sign * scale * q + offset``.
The native wrist frame is given as its pose in the canonical wrist frame, so that one JAAS wrist pose places
every embodiment's hand the same way. The embodiments' native layouts and slot assignments are in
docs/embodiments.md; files are described in docs/jaas.md ("Mapping files"); the shipped ones are templates.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from advdex_common import jaas
from advdex_common.embodiments.base import (
    ClipReport,
    Embodiment,
    jaas_to_wrist,
    native_to_pose,
    pose_to_native,
    wrist_to_jaas,
)
from advdex_common.errors import InputError

MIRROR = np.diag([-1.0, 1.0, 1.0])  # canonical frame: right <-> left hand
NATIVE_MIRROR = np.diag([1.0, -1.0, 1.0])  # a robot's native frame: right <-> left hand
CLIP_TOLERANCE = 1e-6  # float32 rounding of a value at its limit is not clipping
WRIST_NAMES = ("wrist.x", "wrist.y", "wrist.z", "wrist.rx", "wrist.ry", "wrist.rz")


@dataclass(frozen=True)
class SlotMap:
    slot: str  # per-hand slot name, e.g. "index.pip.z"
    gain: float  # sign * scale
    offset: float


@dataclass(frozen=True)
class NativeJoint:
    name: str
    lower: float
    upper: float
    slots: tuple[SlotMap, ...]


class MappedHand(Embodiment):
    """A hand or gripper whose joints map linearly onto JAAS slots."""

    def __init__(
        self,
        name: str,
        joints: tuple[NativeJoint, ...],
        wrist_rotation: np.ndarray,
        wrist_xyz: np.ndarray,
        source: str = "",
    ):
        self.name = name
        self.joints = joints
        self.source = source
        self.joint_names = tuple(j.name for j in joints)
        self.native_names = (*WRIST_NAMES, *self.joint_names)
        self.lower = np.array([j.lower for j in joints])
        self.upper = np.array([j.upper for j in joints])
        # native wrist frame in the canonical wrist frame, per side (left: mirrored both ways)
        self.wrist_in_canonical = {
            "right": (wrist_rotation, wrist_xyz),
            "left": (MIRROR @ wrist_rotation @ NATIVE_MIRROR, MIRROR @ wrist_xyz),
        }
        n_slots = jaas.HAND_DIM
        # to_jaas: slots = q @ gain_matrix + offsets ; from_jaas: q = mean over a joint's slots of the inverse
        self.gain = np.zeros((len(joints), n_slots))
        self.offset = np.zeros(n_slots)
        self.mask = np.zeros(n_slots, bool)
        self.mask[jaas.WRIST] = True
        for k, joint in enumerate(joints):
            for m in joint.slots:
                i = jaas.HAND_SLOT_NAMES.index(m.slot)
                self.gain[k, i] = m.gain
                self.offset[i] = m.offset
                self.mask[i] = True
        self.side_sign = {"right": np.ones(n_slots), "left": _mirror_signs()}
        # read-only: load_mapping hands the same instance to every caller of an unchanged file
        for array in (
            self.lower,
            self.upper,
            self.gain,
            self.offset,
            self.mask,
            wrist_rotation,
            wrist_xyz,
            *self.wrist_in_canonical["left"],
            *self.side_sign.values(),
        ):
            array.flags.writeable = False

    def hand_mask(self, side: str) -> np.ndarray:
        return self.mask.copy()

    def hand_to_jaas(self, native: np.ndarray, side: str) -> np.ndarray:
        r_cn, p_cn = self.wrist_in_canonical[side]
        r_wn, p_wn = native_to_pose(native)
        r_wc = r_wn @ r_cn.T
        p_wc = p_wn - np.einsum("...ij,j->...i", r_wc, p_cn)
        fingers = (native[..., 6:] @ self.gain + self.offset) * self.side_sign[side]
        out = fingers.copy()
        out[..., jaas.WRIST] = wrist_to_jaas(r_wc, p_wc)
        return np.where(self.mask, out, 0.0)

    def hand_from_jaas(self, hand: np.ndarray, side: str) -> tuple[np.ndarray, ClipReport]:
        r_cn, p_cn = self.wrist_in_canonical[side]
        r_wc, p_wc = jaas_to_wrist(hand)
        r_wn = r_wc @ r_cn
        p_wn = p_wc + np.einsum("...ij,j->...i", r_wc, p_cn)
        slots = hand * self.side_sign[side] - self.offset
        # each joint: mean of (slot - offset) / gain over the slots it drives
        inverse = np.where(self.gain != 0, 1.0 / np.where(self.gain != 0, self.gain, 1.0), 0.0)
        counts = (self.gain != 0).sum(axis=1)
        q = slots @ inverse.T / counts
        clipped = np.clip(q, self.lower, self.upper)
        excess = np.abs(q - clipped).reshape(-1, len(self.joints))
        report = ClipReport(self.joint_names, (excess > CLIP_TOLERANCE).sum(0), excess.max(0, initial=0.0))
        return np.concatenate([pose_to_native(r_wn, p_wn), clipped], axis=-1), report


def _mirror_signs() -> np.ndarray:
    """Mirroring a hand maps each Euler joint (a, b, c) to (a, -b, -c)."""
    signs = np.ones(jaas.HAND_DIM)
    signs[jaas.FINGER_JOINTS] = np.tile([1.0, -1.0, -1.0], 15)
    return signs


# libyaml's parser where PyYAML was built with it (its wheels are): the pure-Python one takes 25 ms a hand file
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_mapping(path: str | Path) -> MappedHand:
    """Read and check a mapping file; every problem is an InputError naming the file and the entry. A file
    read before and unchanged since (same size and modification time) gives the same (immutable) hand."""
    path = Path(path)
    try:
        stat = path.stat()
    except FileNotFoundError:
        raise InputError(f"{path}: mapping file not found") from None
    return _load_mapping(path, stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=32)
def _load_mapping(path: Path, mtime_ns: int, size: int) -> MappedHand:
    try:
        spec = yaml.load(path.read_text(), Loader=_YAML_LOADER)
    except FileNotFoundError:
        raise InputError(f"{path}: mapping file not found") from None
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({' '.join(str(err).split())})") from None
    if not isinstance(spec, dict):
        raise InputError(f"{path}: expected a mapping with keys name, side, wrist_frame, joints")
    missing = [k for k in ("name", "wrist_frame", "joints") if k not in spec]
    if missing:
        raise InputError(f"{path}: missing keys {missing}; expected name, side, wrist_frame, joints")
    if spec.get("side", "right") != "right":
        raise InputError(f"{path}: side must be 'right' (describe the right hand; the left is mirrored)")
    frame = spec["wrist_frame"]
    try:
        rotation = np.asarray(frame["rotation"], np.float64)
        xyz = np.asarray(frame["xyz"], np.float64)
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{path}: wrist_frame needs xyz (3 numbers) and rotation (3x3 matrix)") from None
    if rotation.shape != (3, 3) or xyz.shape != (3,):
        raise InputError(
            f"{path}: wrist_frame: expected xyz (3,) and rotation (3,3), got {xyz.shape}, {rotation.shape}"
        )
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0:
        raise InputError(f"{path}: wrist_frame.rotation is not a proper rotation matrix (orthonormal, det +1)")
    if not isinstance(spec["joints"], list) or not spec["joints"]:
        raise InputError(f"{path}: joints must be a non-empty list")
    joints, used = [], set()
    for k, entry in enumerate(spec["joints"]):
        where = f"{path}: joints[{k}]"
        try:
            name, lower, upper = str(entry["name"]), float(entry["lower"]), float(entry["upper"])
            slot_specs = entry["slots"]
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{where}: needs name, lower, upper (numbers) and slots") from None
        if not lower <= upper:
            raise InputError(f"{where} ({name}): lower {lower} > upper {upper}")
        if not isinstance(slot_specs, list) or not slot_specs:
            raise InputError(f"{where} ({name}): slots must be a non-empty list")
        slots = []
        for s in slot_specs:
            slot = s.get("slot") if isinstance(s, dict) else None
            if slot not in jaas.HAND_SLOT_NAMES or slot.startswith("wrist"):
                raise InputError(
                    f"{where} ({name}): unknown finger slot {slot!r}; expected a per-hand finger slot such as "
                    f"'index.pip.z' (joints: {', '.join(jaas.JOINTS)}; axes x, y, z)"
                )
            if slot in used:
                raise InputError(f"{where} ({name}): slot {slot!r} is driven by two joints")
            used.add(slot)
            gain = float(s.get("sign", 1)) * float(s.get("scale", 1.0))
            if gain == 0:
                raise InputError(f"{where} ({name}): slot {slot!r} has a zero sign * scale")
            slots.append(SlotMap(slot, gain, float(s.get("offset", 0.0))))
        joints.append(NativeJoint(name, lower, upper, tuple(slots)))
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise InputError(f"{path}: joint names are not unique: {names}")
    return MappedHand(str(spec["name"]), tuple(joints), rotation, xyz, source=str(path))
