"""MANO ``.npz`` episodes: one episode per file, one hand or both (``right_`` / ``left_`` prefixed keys).

Keys (aliases of public data sets accepted, e.g. ARCTIC's ``rot``/``pose``/``trans``/``shape`` and HO-3D's
``handPose``/``handTrans``/``handBeta``; a 48-number ``poseCoeff``/``fullpose`` = global orient + hand pose):
``global_orient (T,3)``, ``hand_pose (T,45)``, ``transl (T,3)``, optional ``betas``, ``side``, ``j0`` (3,) or
``joints`` (T,21,3) (the subject's own wrist joint), ``flat_hand_mean`` (bool), ``hands_mean`` (45,).
Rotations may be matrices as estimators write them (``global_orient`` (T,3,3), ``hand_pose`` (T,15,3,3)), and
each hand may carry its own per-frame ``{side}_valid`` flags.
"""

from __future__ import annotations

import numpy as np

from advdex_common import jaas
from advdex_common.embodiments import Mano
from advdex_common.errors import InputError
from advdex_common.skeleton import j0 as template_j0
from jaas_map.readers.mano_model import subject_wrist_joint
from jaas_map.readers.npz import NpzInput, check_array, check_flags, read_streams
from jaas_map.readers.rotation_input import rotations_as_axis_angle
from jaas_map.readers.source import SourceEpisode

ORIENT_KEYS = ("global_orient", "rot", "root_orient", "global_rot")
POSE_KEYS = ("hand_pose", "pose", "hand_pose_aa")
FULL_POSE_KEYS = ("poseCoeff", "fullpose", "full_pose", "handPose")
TRANSL_KEYS = ("transl", "trans", "handTrans", "translation")
BETAS_KEYS = ("betas", "shape", "handBeta")
PCA_HINT = (
    "a PCA-coded MANO pose needs the MANO model's PCA basis, which the toolkit does not ship; "
    "convert to 45 axis-angle numbers first (e.g. with manopth/smplx use_pca=False, or hand_pose = coeffs @ "
    "hands_components)"
)


def _hand_prefixes(npz: NpzInput) -> dict[str, str]:
    """side -> key prefix: {'right': 'right_', 'left': 'left_'} for two-hand files, or the single side."""
    prefixed = {
        side: f"{side}_"
        for side in jaas.HANDS
        if any(npz.has(f"{side}_{k}") for k in ORIENT_KEYS + FULL_POSE_KEYS + TRANSL_KEYS)
    }
    if prefixed:
        return prefixed
    side = npz.text("side") or "right"
    if side not in jaas.HANDS:
        raise InputError(f"{npz.path}: 'side' is {side!r}, expected 'right' or 'left'")
    return {side: ""}


def _pose(npz: NpzInput, prefix: str) -> tuple[np.ndarray, np.ndarray, str, str]:
    """(global_orient, hand_pose) as stored (axis-angle or matrices) and the keys they came from."""
    full_key = npz.first(*(prefix + k for k in FULL_POSE_KEYS))
    orient_key = npz.first(*(prefix + k for k in ORIENT_KEYS))
    pose_key = npz.first(*(prefix + k for k in POSE_KEYS))
    if npz.first(*(prefix + k for k in ("hand_pca", "pca_pose", "pose_pca"))):
        raise InputError(f"{npz.path}: {PCA_HINT}")
    if orient_key is None and full_key is not None:
        full = npz.arrays[full_key]
        if full.ndim != 2 or full.shape[1] != 48:
            if full.ndim == 2 and full.shape[1] < 48:
                raise InputError(f"{npz.path}: {full_key!r} has {full.shape[1]} numbers per frame: {PCA_HINT}")
            raise InputError(f"{npz.path}: {full_key!r} has shape {full.shape}, expected (T, 48) = 3 + 45")
        return full[:, :3], full[:, 3:], full_key, full_key
    orient = npz.require("the global orientation", *(prefix + k for k in ORIENT_KEYS + FULL_POSE_KEYS))
    pose = npz.require("the hand pose", *(prefix + k for k in POSE_KEYS))
    if pose.ndim == 2 and pose.shape[1] < 45:
        raise InputError(f"{npz.path}: {pose_key!r} has {pose.shape[1]} numbers per frame: {PCA_HINT}")
    return orient, pose, orient_key, pose_key


def _j0(npz: NpzInput, prefix: str, side: str, transl: np.ndarray, mano_model: str | None) -> tuple[np.ndarray, str]:
    """The subject's wrist joint in the model frame (given, derived from world joints, from betas through the
    user's MANO model, or the mean shape's) and a note when betas were there but could not be used."""
    if npz.has(prefix + "j0"):
        return check_array(npz.path, prefix + "j0", npz.arrays[prefix + "j0"].reshape(1, -1), (3,))[0], ""
    if npz.has(prefix + "joints"):
        joints = check_array(npz.path, prefix + "joints", npz.arrays[prefix + "joints"], (21, 3), len(transl))
        offsets = joints[:, 0] - transl
        if np.ptp(offsets, axis=0).max() > 2e-3:
            spread = np.ptp(offsets, axis=0).max() * 1e3
            raise InputError(
                f"{npz.path}: {prefix}joints[:, 0] - {prefix}transl varies by {spread:.1f}"
                " mm over the episode; expected a constant wrist offset J0 (are joints and transl in the same frame?)"
            )
        return offsets.mean(axis=0), ""
    betas = _betas(npz, prefix)
    if betas is None or not betas.any():
        return template_j0(side), ""
    if mano_model is not None:
        return subject_wrist_joint(mano_model, side, betas), ""
    return template_j0(side), (
        "MANO betas ignored: the wrist joint J0 is the mean shape's (pass --mano-model DIR with your MANO model "
        "files to use the subject's)"
    )


def _betas(npz: NpzInput, prefix: str) -> np.ndarray | None:
    """The shape parameters, (B,); per-frame betas (T, B) (an estimator's, frame by frame) are averaged."""
    key = npz.first(*(prefix + k for k in BETAS_KEYS))
    if key is None:
        return None
    betas = npz.arrays[key]
    betas = betas.reshape(1, -1) if betas.ndim == 1 else betas
    return check_array(npz.path, key, betas, betas.shape[1:]).mean(axis=0)


def _hand_valid(npz: NpzInput, prefix: str, side: str, frames: int) -> np.ndarray | None:
    """The per-frame flags of one hand of a two-hand file (``right_valid`` / ``left_valid``), if given."""
    key = f"{side}_valid"
    return check_flags(npz.path, key, npz.arrays[key], frames) if prefix and npz.has(key) else None


def read_mano(path: str, *, pose_space: str = "flat", mano_model: str | None = None) -> SourceEpisode:
    """One MANO episode; ``pose_space`` says whether ``hand_pose`` is relative to the flat hand or MANO's mean;
    ``mano_model`` is a directory of the user's MANO model files (the subject's J0 from betas)."""
    npz = NpzInput(path)
    prefixes = _hand_prefixes(npz)
    natives, j0s, valid, notes, frames, given = {}, {}, {}, set(), None, []
    for side, prefix in prefixes.items():
        orient, pose, orient_key, pose_key = _pose(npz, prefix)
        frames = len(orient) if frames is None else frames
        orient = rotations_as_axis_angle(path, orient_key, orient, 1, frames)
        pose = rotations_as_axis_angle(path, pose_key, pose, 15, frames)
        transl_keys = tuple(prefix + k for k in TRANSL_KEYS)
        transl = npz.require("the translation", *transl_keys)
        transl = check_array(path, npz.first(*transl_keys), transl, (3,), frames)
        space = pose_space
        if npz.has(prefix + "flat_hand_mean") or npz.has("flat_hand_mean"):
            flat = bool(npz.arrays.get(prefix + "flat_hand_mean", npz.arrays.get("flat_hand_mean")))
            space = "flat" if flat else "mean"
        if space == "mean":
            mean_key = prefix + "hands_mean" if npz.has(prefix + "hands_mean") else "hands_mean"
            if not npz.has(mean_key):
                raise InputError(
                    f"{path}: hand_pose is relative to MANO's mean pose (flat_hand_mean=False) but no "
                    f"{prefix}hands_mean (45,) array is given; add it from your MANO model file, or convert the "
                    "pose to the flat-hand convention"
                )
            pose = pose + check_array(path, mean_key, npz.arrays[mean_key].reshape(1, -1), (45,))[0]
        j0s[side], note = _j0(npz, prefix, side, transl, mano_model)
        if npz.has(prefix + "j0") or npz.has(prefix + "joints"):
            given.append(side)
        notes.add(note)
        natives[side] = np.concatenate([transl, orient, pose], axis=1)
        if (flags := _hand_valid(npz, prefix, side, frames)) is not None:
            valid[side] = flags
    if not frames:
        raise InputError(f"{path}: the episode has no frames")
    return SourceEpisode(
        path=path,
        embodiment=Mano(j0s),
        native=native_pair(natives, frames),
        hands=observed_hands(natives, valid),
        hand_valid=valid or None,
        notes=tuple(sorted(notes - {""})),
        j0_from_file=tuple(given),
        **read_streams(npz, frames),
    )


def native_pair(natives: dict[str, np.ndarray], frames: int) -> np.ndarray:
    """(T, 102) [right, left] MANO native vectors; an absent hand is zeros."""
    native = np.zeros((frames, 2 * len(Mano.native_names)))
    for k, side in enumerate(jaas.HANDS):
        if side in natives:
            native[:, k * 51 : (k + 1) * 51] = natives[side]
    return native


def observed_hands(natives: dict, valid: dict[str, np.ndarray]) -> tuple[str, ...]:
    """The hands present and seen in at least one frame: a hand never seen is masked out entirely, not stored
    as observed with placeholder poses."""
    return tuple(side for side in jaas.HANDS if side in natives and valid.get(side, np.ones(1, bool)).any())
