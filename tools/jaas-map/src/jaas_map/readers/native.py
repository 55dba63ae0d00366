"""Robot-hand and gripper ``.npz`` episodes: ``qpos (T, D)`` in the embodiment's native layout.

One hand: ``qpos`` (with optional ``side``); both: ``right_qpos`` and ``left_qpos``. D is 6 (wrist position,
axis-angle) + the mapping's joints: 19 for ``dexh13``, 7 for ``gripper``. Optionally the commanded targets in the
same layout, ``action`` (or ``right_action`` / ``left_action``): action[t] is the command given at frame t.
"""

from __future__ import annotations

import numpy as np

from advdex_common import jaas
from advdex_common.embodiments import MappedHand
from advdex_common.errors import InputError
from jaas_map.readers.npz import NpzInput, check_array, read_streams
from jaas_map.readers.source import SourceEpisode


def check_native(path: str, key: str, qpos: np.ndarray, hand: MappedHand, frames: int | None) -> np.ndarray:
    """Shape, finiteness and radians of a native (T, D) array."""
    qpos = check_array(path, key, qpos, (hand.native_dim,), frames)
    check_array(path, f"{key}[:, 3:6] (wrist axis-angle)", qpos[:, 3:6], (3,), angles=True)
    return qpos


def read_native(path: str, hand: MappedHand) -> SourceEpisode:
    npz = NpzInput(path)
    keys = {side: f"{side}_qpos" for side in jaas.HANDS if npz.has(f"{side}_qpos")}
    if not keys:
        side = npz.text("side") or "right"
        if side not in jaas.HANDS:
            raise InputError(f"{path}: 'side' is {side!r}, expected 'right' or 'left'")
        npz.require(f"the {hand.name} joint positions", "qpos", "right_qpos", "left_qpos")
        keys = {side: "qpos"}
    native = _pair(npz, keys, hand, None)
    frames = len(native)
    actions = {side: key.replace("qpos", "action") for side, key in keys.items()}
    present = [side for side, key in actions.items() if npz.has(key)]
    if present and len(present) != len(keys):
        missing = ", ".join(actions[side] for side in keys if side not in present)
        raise InputError(f"{path}: has commanded actions for some hands but not {missing}; give them for every hand")
    action = _pair(npz, actions, hand, frames) if present else None
    return SourceEpisode(
        path=path, embodiment=hand, native=native, hands=tuple(keys), action=action, **read_streams(npz, frames)
    )


def _pair(npz: NpzInput, keys: dict[str, str], hand: MappedHand, frames: int | None) -> np.ndarray:
    """(T, 2D) [right, left] native arrays from the files' per-hand ``keys``; an absent hand is zeros."""
    native = None
    for k, side in enumerate(jaas.HANDS):
        if side not in keys:
            continue
        qpos = check_native(npz.path, keys[side], npz.arrays[keys[side]], hand, frames)
        frames = len(qpos)
        if native is None:
            native = np.zeros((frames, 2 * hand.native_dim))
        native[:, k * hand.native_dim : (k + 1) * hand.native_dim] = qpos
    return native
