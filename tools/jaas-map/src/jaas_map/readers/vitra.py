"""VITRA human-video annotation episodes (``--from vitra``): one ``.npy`` per episode, a pickled dict.

Per hand (``right``, ``left``): ``global_orient_worldspace`` (T,3,3), ``hand_pose`` (T,15,3,3),
``transl_worldspace`` (T,3), ``kept_frames`` (T) 0/1, ``beta`` (10), ``joints_worldspace`` (T,21,3); and the
episode's ``text`` (per hand, a list of (description, (start, end))) and ``anno_type`` (the hand the episode is
about). The conventions, from microsoft/VITRA's own loading code (docs/jaas-map.md, "VITRA"):

- ``transl_worldspace`` is the world position of the wrist joint J0 (vertices = R (V - J0) + t), so it is the
  JAAS wrist position as is;
- ``hand_pose`` is the rotation of each joint relative to the flat hand (smplx's MANOLayer with matrices adds
  no mean pose);
- left hands are posed with the right-hand model and mirrored (x negated) before ``global_orient_worldspace``:
  in the left model's own terms the wrist rotation is the same and each joint rotation is conjugated by the
  mirror, axis-angle (a, b, c) -> (a, -b, -c).
"""

from __future__ import annotations

import numpy as np

from advdex_common import jaas
from advdex_common.embodiments import Mano
from advdex_common.errors import InputError
from advdex_common.skeleton import j0 as template_j0
from jaas_map.readers.mano import native_pair, observed_hands
from jaas_map.readers.npz import check_array, check_flags
from jaas_map.readers.rotation_input import rotations_as_axis_angle
from jaas_map.readers.safe_pickle import load_pickled_npy
from jaas_map.readers.source import SourceEpisode

HAND_KEYS = ("global_orient_worldspace", "hand_pose", "transl_worldspace", "kept_frames")
MIRROR_AXIS_ANGLE = np.array([1.0, -1.0, -1.0])  # a rotation conjugated by diag(-1, 1, 1), in axis-angle
DOMAIN = "human_video"


def read_vitra(path: str) -> SourceEpisode:
    """One VITRA episode as MANO native vectors (mean-shape J0: the wrist position is taken as given)."""
    episode = load_pickled_npy(path)
    if not isinstance(episode, dict):
        raise InputError(f"{path}: expected a dict of episode annotations, got {type(episode).__name__}")
    sides = [side for side in jaas.HANDS if isinstance(episode.get(side), dict)]
    if not sides:
        raise InputError(f"{path}: no 'right' or 'left' hand dict; found keys: {', '.join(sorted(map(str, episode)))}")
    natives, valid, frames = {}, {}, None
    for side in sides:
        hand = episode[side]
        missing = [key for key in HAND_KEYS if key not in hand]
        if missing:
            raise InputError(f"{path}: {side} hand lacks {', '.join(missing)}; found keys: {', '.join(sorted(hand))}")
        kept = np.asarray(hand["kept_frames"])
        frames = len(kept) if frames is None else frames
        valid[side] = check_flags(path, f"{side}.kept_frames", kept, frames)
        if valid[side].any():  # a hand never kept is masked out; its arrays may be placeholders
            natives[side] = _hand_native(path, side, hand, valid[side])
    if not frames:
        raise InputError(f"{path}: the episode has no frames")
    return SourceEpisode(
        path=path,
        embodiment=Mano(),
        native=native_pair(natives, frames),
        hands=observed_hands(natives, valid),
        hand_valid=valid,
        instruction=_instruction(path, episode),
        domain=DOMAIN,
    )


def _hand_native(path: str, side: str, hand: dict, kept: np.ndarray) -> np.ndarray:
    """(T, 51) MANO native of one hand; frames not kept get identity rotations and the last kept position,
    as VITRA's loader does (their values are unused placeholders: the mask hides them)."""
    frames = len(kept)
    orient = _kept_rotations(path, f"{side}.global_orient_worldspace", hand["global_orient_worldspace"], kept, 1)
    pose = _kept_rotations(path, f"{side}.hand_pose", hand["hand_pose"], kept, 15)
    orient = rotations_as_axis_angle(path, f"{side}.global_orient_worldspace", orient, 1, frames)
    pose = rotations_as_axis_angle(path, f"{side}.hand_pose", pose, 15, frames)
    if side == "left":
        pose = (pose.reshape(frames, 15, 3) * MIRROR_AXIS_ANGLE).reshape(frames, 45)
    wrist = np.asarray(hand["transl_worldspace"])
    if wrist.shape == (frames, 3):
        wrist = wrist[_last_kept(kept)]
    wrist = check_array(path, f"{side}.transl_worldspace", wrist, (3,), frames)
    return np.concatenate([wrist - template_j0(side), orient, pose], axis=1)


def _kept_rotations(path: str, key: str, value, kept: np.ndarray, joints: int) -> np.ndarray:
    """A float64 copy of (T, [joints,] 3, 3) matrices with the frames not kept set to the identity."""
    value = np.asarray(value)
    shape = (len(kept), 3, 3) if joints == 1 else (len(kept), joints, 3, 3)
    if value.dtype.kind not in "iuf":
        raise InputError(f"{path}: {key!r} must be numeric, got dtype {value.dtype}")
    if value.shape != shape:
        want = ", ".join(["T", *map(str, shape[1:])])
        raise InputError(f"{path}: {key!r} has shape {value.shape}, expected ({want}) with T = {len(kept)}")
    value = value.astype(np.float64)
    value[~kept] = np.eye(3)
    return value


def _last_kept(kept: np.ndarray) -> np.ndarray:
    """Index of the last kept frame at or before each frame (the first kept one before it)."""
    index = np.where(kept, np.arange(len(kept)), -1)
    index = np.maximum.accumulate(index)
    return np.where(index < 0, np.argmax(kept), index)


def _instruction(path: str, episode: dict) -> str | None:
    """The description of the hand the episode is about (``anno_type``), else of the other hand."""
    text = episode.get("text")
    if text is None or isinstance(text, str):
        return text
    if not isinstance(text, dict):
        raise InputError(f"{path}: 'text' must be a dict of per-hand descriptions, got {type(text).__name__}")
    primary = episode.get("anno_type", "right")
    for side in (primary, *(s for s in jaas.HANDS if s != primary)):
        entries = text.get(side) or []
        if entries:
            description = entries[0][0] if isinstance(entries[0], list | tuple) else entries[0]
            if not isinstance(description, str):
                raise InputError(f"{path}: text[{side!r}][0] must start with a description string")
            return description
    return None
