"""Inputs of the metrics: keypoint files and prediction stores, both turned into ``HandKeypoints``."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from advdex_common.errors import InputError
from advdex_common.jaas import FINGER_JOINTS, HAND_DIM, HANDS, WRIST_R6D, hands_present
from advdex_common.kinematics import jaas_keypoints, keypoint_mask
from advdex_common.loaders import load_npz
from advdex_common.predictions import PredictionStore, open_predictions
from advdex_common.units import MAX_TRANSLATION_M

N_KEYPOINTS = 21
MAX_RADIUS_M = MAX_TRANSLATION_M  # farther than this from the origin: the input is in millimetres, not metres


@dataclass(frozen=True)
class JointAngles:
    """Finger-joint Euler angles (radians) of a prediction store's JAAS, per hand (right then left): ``pred``,
    ``gt`` and ``active`` (the mask keeps the slot) (M, H, 2, 45); ``state`` (M, 2, 45), NaN for a hand the
    state does not hold."""

    pred: np.ndarray
    gt: np.ndarray
    active: np.ndarray
    state: np.ndarray


@dataclass(frozen=True)
class HandKeypoints:
    """Predicted and ground-truth keypoints in metres, the one form the metrics read.

    ``pred``, ``gt``: (M, H, J, 21, 3) for M samples, H horizon steps and J hands (1 for a keypoint file,
    2 for a prediction store: right then left); ``valid``: (M, H, J, 21), False where a keypoint is masked.
    ``state`` / ``state_valid``: (M, J, 21, 3) / (M, J, 21), the hand the prediction started from (NaN where
    the state does not hold it). ``angles``: the finger-joint angles, for a prediction store only.
    ``excluded``: keypoint entries masked out before evaluation, by reason."""

    pred: np.ndarray
    gt: np.ndarray
    valid: np.ndarray
    object_points: np.ndarray | None = None
    state: np.ndarray | None = None
    state_valid: np.ndarray | None = None
    sample_task: np.ndarray | None = None
    sample_domain: np.ndarray | None = None
    excluded: dict[str, int] = field(default_factory=dict)
    source: str = "arrays"
    angles: JointAngles | None = None

    def __post_init__(self):
        m, h, j = self.pred.shape[:3]
        if m == 0 or h == 0:
            raise InputError(f"{self.source}: no samples to evaluate (pred has shape {self.pred.shape})")
        if (self.state is None) != (self.state_valid is None):
            raise InputError(f"{self.source}: state and state_valid go together")
        for name, got, expected in (
            ("valid", self.valid, (m, h, j, N_KEYPOINTS)),
            ("state", self.state, (m, j, N_KEYPOINTS, 3)),
            ("state_valid", self.state_valid, (m, j, N_KEYPOINTS)),
            ("sample_task", self.sample_task, (m,)),
            ("sample_domain", self.sample_domain, (m,)),
        ):
            if got is not None and got.shape != expected:
                raise InputError(f"{self.source}: {name} must have shape {expected}, got {got.shape}")
        valid_gt = np.isfinite(self.gt).all(-1) | ~self.valid
        if not valid_gt.all():
            raise InputError(
                f"{self.source}: gt has {int((~valid_gt).sum())} non-finite valid keypoint(s); "
                "mark them not valid (valid=False / masked) instead"
            )
        if self.angles is not None and not np.isfinite(self.angles.gt[self.angles.active]).all():
            raise InputError(f"{self.source}: gt has non-finite active finger-joint angle(s); mask them instead")
        _check_metres(self.pred, f"{self.source}: pred", self.valid)
        _check_metres(self.gt, f"{self.source}: gt", self.valid)
        _check_metres(self.state, f"{self.source}: state", self.state_valid)
        _check_metres(self.object_points, f"{self.source}: object_points")


def _check_metres(points: np.ndarray | None, where: str, valid: np.ndarray | None = None) -> None:
    """InputError when a finite (valid) point lies farther than MAX_RADIUS_M from the origin."""
    if points is not None and valid is not None and not valid.all():
        points = points[valid]
    if points is None or points.size == 0 or np.fmax.reduce(np.abs(points), axis=None) <= MAX_RADIUS_M / np.sqrt(3):
        return
    radius = np.linalg.norm(points.astype(np.float64), axis=-1)
    far = np.max(radius[np.isfinite(radius)], initial=0.0)
    if far > MAX_RADIUS_M:
        raise InputError(
            f"{where} has points up to {far:.1f} m from the origin; expected metres "
            f"(nothing farther than {MAX_RADIUS_M:g} m), got what looks like millimetres"
        )


def _numbers(source: str, name: str, values) -> np.ndarray:
    """``values`` as float64; InputError for strings, objects or anything else that is not real numbers."""
    values = np.asarray(values)
    if values.dtype.kind not in "biuf":
        raise InputError(f"{source}: {name} must be real numbers, got dtype {values.dtype}")
    return values.astype(np.float64)


def from_arrays(
    pred,
    gt,
    valid=None,
    object_points=None,
    state_keypoints=None,
    sample_task=None,
    sample_domain=None,
    source: str = "arrays",
) -> HandKeypoints:
    """Keypoints of one hand in the keypoint-file layout: ``pred``, ``gt`` (M, H, 21, 3) metres, ``valid``
    (M, H, 21) bool, ``object_points`` (M, P, 3), ``state_keypoints`` (M, 21, 3)."""
    pred, gt = _numbers(source, "pred", pred), _numbers(source, "gt", gt)
    if pred.ndim != 4 or pred.shape[2:] != (N_KEYPOINTS, 3):
        raise InputError(f"{source}: pred must have shape (M, H, {N_KEYPOINTS}, 3), got {pred.shape}")
    if gt.shape != pred.shape:
        dims = ("sample counts (M)", "horizons (H)", "keypoint counts", "coordinate counts")
        what = next((d for d, a, b in zip(dims, pred.shape, gt.shape, strict=False) if a != b), "shapes")
        what = what if gt.ndim == 4 else "shapes"
        raise InputError(f"{source}: pred and gt {what} disagree: pred {pred.shape} vs gt {gt.shape}")
    m, h = pred.shape[:2]
    if valid is None:
        valid = np.ones((m, h, N_KEYPOINTS), bool)
    valid = np.asarray(valid)
    if valid.shape != (m, h, N_KEYPOINTS) or valid.dtype != bool:
        raise InputError(
            f"{source}: valid must be bool of shape {(m, h, N_KEYPOINTS)}, got {valid.dtype} {valid.shape}"
        )
    if object_points is not None:
        object_points = np.asarray(object_points)
        if object_points.dtype.kind != "f":
            object_points = _numbers(source, "object_points", object_points)
        if object_points.ndim != 3 or object_points.shape[0] != m or object_points.shape[2] != 3:
            raise InputError(f"{source}: object_points must have shape ({m}, P, 3), got {object_points.shape}")
    state = state_valid = None
    if state_keypoints is not None:
        state = _numbers(source, "state_keypoints", state_keypoints)
        if state.shape != (m, N_KEYPOINTS, 3):
            raise InputError(f"{source}: state_keypoints must have shape {(m, N_KEYPOINTS, 3)}, got {state.shape}")
        state = state[:, None]
        state_valid = np.isfinite(state).all(-1) & valid[:, 0, None]
    return HandKeypoints(
        pred=pred[:, :, None],
        gt=gt[:, :, None],
        valid=valid[:, :, None],
        object_points=object_points,
        state=state,
        state_valid=state_valid,
        sample_task=None if sample_task is None else np.asarray(sample_task, str),
        sample_domain=None if sample_domain is None else np.asarray(sample_domain, str),
        excluded={"not_valid": int((~valid).sum())},
        source=source,
    )


_KEYPOINT_FILE_KEYS = ("pred", "gt", "valid", "object_points", "state_keypoints", "sample_task", "sample_domain")


def load_keypoint_file(path: str | os.PathLike) -> HandKeypoints:
    """Read a keypoint file (.npz): ``pred``, ``gt`` and the optional arrays of ``from_arrays``."""
    path = os.fspath(path)
    arrays = load_npz(path, _KEYPOINT_FILE_KEYS)
    missing = [key for key in ("pred", "gt") if key not in arrays]
    if missing:
        raise InputError(f"keypoint file {path} has no {' or '.join(missing)} array (expected pred, gt (M, H, 21, 3))")
    return from_arrays(**arrays, source=path)


def _per_hand(jaas: np.ndarray) -> np.ndarray:
    """(..., 108) -> (..., 2, 54), right then left."""
    return jaas.reshape(*jaas.shape[:-1], len(HANDS), HAND_DIM)


def from_prediction_store(store: PredictionStore) -> HandKeypoints:
    """Both hands' keypoints and finger-joint angles of a prediction store, by the canonical-hand forward
    kinematics.

    A keypoint is valid where the ground-truth mask keeps its wrist and every joint on its chain; the state's
    keypoints use the mask of the chunk's first frame. A hand whose state has an all-zero wrist rotation is one
    the state does not hold (masked slots carry 0, and no rotation is all zeros): its state is NaN, not a hand
    collapsed onto the origin."""
    pred, gt, state = (x.astype(np.float64) for x in (store.pred, store.gt, store.state))
    held = _per_hand(state)[..., WRIST_R6D].any(-1)  # (M, 2)
    valid = np.asarray(keypoint_mask(store.mask), bool)
    state_keypoints = np.where(held[..., None, None], np.asarray(jaas_keypoints(state)), np.nan)
    present = np.stack([hands_present(store.mask)[hand] for hand in HANDS], axis=-1)
    hand_absent = int((~present).sum()) * N_KEYPOINTS
    angles = JointAngles(
        pred=_per_hand(pred)[..., FINGER_JOINTS],
        gt=_per_hand(gt)[..., FINGER_JOINTS],
        active=_per_hand(store.mask)[..., FINGER_JOINTS],
        state=np.where(held[..., None], _per_hand(state)[..., FINGER_JOINTS], np.nan),
    )
    return HandKeypoints(
        pred=np.asarray(jaas_keypoints(pred)),
        gt=np.asarray(jaas_keypoints(gt)),
        valid=valid,
        object_points=store.object_points,
        state=state_keypoints,
        state_valid=valid[:, 0] & np.isfinite(state_keypoints).all(-1),
        angles=angles,
        sample_task=store.sample_task,
        sample_domain=store.sample_domain,
        excluded={"hand_absent": hand_absent, "masked_chain": int((~valid).sum()) - hand_absent},
        source=store.url,
    )


def load(source: str | os.PathLike | PredictionStore | HandKeypoints) -> HandKeypoints:
    """Keypoints of any input: a keypoint file (``*.npz``), a prediction store (path, URL or opened)."""
    if isinstance(source, HandKeypoints):
        return source
    if isinstance(source, PredictionStore):
        return from_prediction_store(source)
    source = os.fspath(source)
    if source.endswith(".npz"):
        return load_keypoint_file(source)
    return from_prediction_store(open_predictions(source))
