"""The metrics: d_h-o, MPJPE (absolute, root-relative, Procrustes-aligned), MWTE, PCK-AUC, breakdowns and
bootstrap confidence intervals, all in millimetres (the finger-joint angle error in radians), for the model's
prediction and, through the same functions, for the hold-still baseline.

Every headline number is a ratio of per-sample sums (error sums over counts; per keypoint for the FreiHAND
figures), so the bootstrap resamples those sums with multinomial weights instead of recomputing anything.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from advdex_common.jaas import FINGERS
from advdex_common.predictions import PredictionStore
from hand_metrics import baseline
from hand_metrics.distance import min_distances
from hand_metrics.inputs import N_KEYPOINTS, HandKeypoints, load
from hand_metrics.procrustes import align

THRESHOLDS_MM = np.linspace(0.0, 50.0, 100)
_NOISE_MM = 1e-6  # errors below this count as 0 at the 0 mm threshold (float noise of an exact alignment)
SCALARS = (
    "d_ho_mm",
    "d_ho_init_mm",
    "mpjpe_mm",
    "mpjpe_ra_mm",
    "pa_mpjpe_mm",
    "mwte_mm",
    "mwte_step1_mm",
    "joint_angle_err_rad",
)
PER_KEYPOINT = ("mpjpe_kp_mean_mm", "auc_0_50", "auc_0_50_pa")
HEADLINE = SCALARS + PER_KEYPOINT
# The hold-still hand never moves: its d_h-o is d_h-o init (up to the first frame's mask), which the summary has.
COMPARED = tuple(key for key in HEADLINE if key not in ("d_ho_mm", "d_ho_init_mm"))
FINGER_KEYPOINTS = {finger: slice(1 + 4 * i, 5 + 4 * i) for i, finger in enumerate(FINGERS)}
_BOOTSTRAP_BLOCK = 100


def _auc_weights() -> np.ndarray:
    """``tail[i]`` = trapezoid weight of thresholds ``i..`` over the span, so that an error e adds
    ``tail[searchsorted(THRESHOLDS_MM, e)]`` to the area under its keypoint's PCK curve (PCK counts e <= t)."""
    dt = THRESHOLDS_MM[1] - THRESHOLDS_MM[0]
    weights = np.full(len(THRESHOLDS_MM), dt)
    weights[[0, -1]] = dt / 2
    span = THRESHOLDS_MM[-1] - THRESHOLDS_MM[0]
    return np.append(np.cumsum(weights[::-1])[::-1] / span, 0.0)


_AUC_TAIL = _auc_weights()


def _auc_terms(errors_mm: np.ndarray) -> np.ndarray:
    return _AUC_TAIL[np.searchsorted(THRESHOLDS_MM, errors_mm - _NOISE_MM, side="left")]


def _finish(sums: np.ndarray, counts: np.ndarray) -> dict[str, np.ndarray]:
    """Headline values from summed statistics (..., F): scalar ratios, then per-keypoint ratios averaged over
    the keypoints that have entries."""
    have = counts > 0
    ratio = np.divide(sums, counts, out=np.zeros_like(sums), where=have)
    out = {key: np.where(have[..., i], ratio[..., i], np.nan) for i, key in enumerate(SCALARS)}
    for j, key in enumerate(PER_KEYPOINT):
        block = slice(len(SCALARS) + j * N_KEYPOINTS, len(SCALARS) + (j + 1) * N_KEYPOINTS)
        n = have[..., block].sum(-1)
        out[key] = np.divide(ratio[..., block].sum(-1), n, out=np.full(n.shape, np.nan), where=n > 0)
    return out


def _bootstrap_ci(sums: np.ndarray, counts: np.ndarray, n: int, seed: int) -> dict[str, np.ndarray]:
    """2.5 and 97.5 percentiles of every headline value over ``n`` resamples of the samples."""
    rng = np.random.default_rng(seed)
    m = len(sums)
    draws = {key: [] for key in HEADLINE}
    for start in range(0, n, _BOOTSTRAP_BLOCK):
        b = min(_BOOTSTRAP_BLOCK, n - start)
        picks = rng.integers(0, m, size=(b, m)) + m * np.arange(b)[:, None]
        weights = np.bincount(picks.ravel(), minlength=b * m).reshape(b, m).astype(np.float64)
        for key, values in _finish(weights @ sums, weights @ counts).items():
            draws[key].append(values)
    out = {}
    for key, chunks in draws.items():
        values = np.concatenate(chunks)
        values = values[np.isfinite(values)]
        out[key] = np.percentile(values, [2.5, 97.5]) if len(values) else None
    return out


def _pck_curve(errors_mm: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per-keypoint PCK over THRESHOLDS_MM, averaged over the keypoints that have entries (FreiHAND)."""
    curves = []
    for k in range(errors_mm.shape[-1]):
        e = np.sort(errors_mm[..., k][valid[..., k]])
        if len(e):
            curves.append(np.searchsorted(e, THRESHOLDS_MM + _NOISE_MM, side="right") / len(e))
    return np.mean(curves, axis=0) if curves else np.full(len(THRESHOLDS_MM), np.nan)


def _num(x) -> float | None:
    return round(float(x), 6) if x is not None and np.isfinite(x) else None


def _mean(total, count) -> float | None:
    return _num(total / count) if count else None


def _groups(labels: np.ndarray | None, sums, counts, invalid) -> dict | None:
    if labels is None:
        return None
    out = {}
    for label in np.unique(labels):
        rows = labels == label
        values = _finish(sums[rows].sum(0), counts[rows].sum(0))
        out[str(label)] = {key: _num(values[key]) for key in HEADLINE}
        out[str(label)] |= {"n_samples": int(rows.sum()), "n_invalid": int(invalid[rows].sum())}
    return out


def _ratio(model: float, held: float) -> float | None:
    """model / baseline; None where either is undefined or the baseline is 0 (NaN > 0 is False)."""
    return _num(model / held) if held > 0 else None


@dataclass(frozen=True)
class _Errors:
    """Per-entry errors of one prediction (mm; radians for joint angles) and the entries each metric counts."""

    valid: np.ndarray  # (M, H, J, 21), and so the errors
    err: np.ndarray
    ra_valid: np.ndarray
    err_ra: np.ndarray
    pa_valid: np.ndarray
    err_pa: np.ndarray
    auc: np.ndarray
    auc_pa: np.ndarray
    angle_active: np.ndarray  # (M, H, J, 45); (M, H, J, 0) for an input without joint angles
    angle_err: np.ndarray


def _invalid_samples(data: HandKeypoints) -> np.ndarray:
    """(M,) True where a counted prediction (a valid keypoint or an active joint angle) is NaN or Inf."""
    invalid = (~np.isfinite(data.pred).all(-1) & data.valid).any((1, 2, 3))
    if data.angles is not None:
        invalid |= (~np.isfinite(data.angles.pred) & data.angles.active).any((1, 2, 3))
    return invalid


def _counted(data: HandKeypoints, invalid: np.ndarray) -> np.ndarray:
    return data.valid & ~invalid[:, None, None, None]


def _angle_errors(data: HandKeypoints, invalid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which finger-joint angles count, and their absolute errors (radians)."""
    if data.angles is None:
        return np.zeros((*data.valid.shape[:3], 0), bool), np.zeros((*data.valid.shape[:3], 0))
    active = data.angles.active & ~invalid[:, None, None, None]
    difference = np.where(active, data.angles.pred - data.angles.gt, 0.0)
    return active, np.abs((difference + np.pi) % (2 * np.pi) - np.pi)  # angles 2 pi apart are one rotation


def _errors(data: HandKeypoints, invalid: np.ndarray) -> _Errors:
    """The errors of ``data.pred`` against ``data.gt`` on the valid entries of the samples not ``invalid``."""
    valid = _counted(data, invalid)
    pred = np.where(valid[..., None], data.pred, 0.0)
    gt = np.where(valid[..., None], data.gt, 0.0)
    err = 1000.0 * np.linalg.norm(pred - gt, axis=-1)
    pa_valid = valid & (valid.sum(-1) >= 3)[..., None]
    err_pa = 1000.0 * np.linalg.norm(align(pred, gt, pa_valid) - gt, axis=-1)
    angle_active, angle_err = _angle_errors(data, invalid)
    return _Errors(
        valid=valid,
        err=err,
        ra_valid=valid & valid[..., :1],
        err_ra=1000.0 * np.linalg.norm((pred - pred[..., :1, :]) - (gt - gt[..., :1, :]), axis=-1),
        pa_valid=pa_valid,
        err_pa=err_pa,
        auc=_auc_terms(err),
        auc_pa=_auc_terms(err_pa),
        angle_active=angle_active,
        angle_err=angle_err,
    )


def _hand_object_distances(data: HandKeypoints, pred, valid, invalid) -> tuple[np.ndarray, np.ndarray, dict]:
    """d_h-o and d_h-o init per sample (mm, NaN where undefined), and the reasons for a null mean."""
    m = len(pred)
    null_reasons = {}
    if data.object_points is None:
        reason = "no object point cloud in the input"
        return np.full(m, np.nan), np.full(m, np.nan), {"d_ho_mm": reason, "d_ho_init_mm": reason}
    queries = [(pred[..., 1:, :].reshape(m, -1, 3), valid[..., 1:].reshape(m, -1))]
    if data.state is not None:
        state_valid = data.state_valid & ~invalid[:, None, None]
        queries.append((data.state[..., 1:, :].reshape(m, -1, 3), state_valid[..., 1:].reshape(m, -1)))
    else:
        null_reasons["d_ho_init_mm"] = "no state keypoints in the input"
    distances = [1000.0 * d for d in min_distances(data.object_points, queries)]
    d_ho, d_ho_init = distances[0], distances[1] if data.state is not None else np.full(m, np.nan)
    for key, d, what in (("d_ho_mm", d_ho, "predicted"), ("d_ho_init_mm", d_ho_init, "state")):
        if not np.isfinite(d).any():
            null_reasons.setdefault(key, f"no sample has both valid {what} finger keypoints and object points")
    return d_ho, d_ho_init, null_reasons


def _sample_sums(e: _Errors, d_ho: np.ndarray, d_ho_init: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the sums and counts of every headline value (SCALARS, then 21 columns per PER_KEYPOINT)."""
    per_sample = [
        (np.nan_to_num(d_ho), np.isfinite(d_ho)),
        (np.nan_to_num(d_ho_init), np.isfinite(d_ho_init)),
        ((e.err * e.valid).sum((1, 2, 3)), e.valid.sum((1, 2, 3))),
        ((e.err_ra * e.ra_valid).sum((1, 2, 3)), e.ra_valid.sum((1, 2, 3))),
        ((e.err_pa * e.pa_valid).sum((1, 2, 3)), e.pa_valid.sum((1, 2, 3))),
        ((e.err[..., 0] * e.valid[..., 0]).sum((1, 2)), e.valid[..., 0].sum((1, 2))),
        ((e.err[:, 0, :, 0] * e.valid[:, 0, :, 0]).sum(1), e.valid[:, 0, :, 0].sum(1)),
        ((e.angle_err * e.angle_active).sum((1, 2, 3)), e.angle_active.sum((1, 2, 3))),
    ]
    per_keypoint = [  # (M, 21) each, in PER_KEYPOINT order
        ((e.err * e.valid).sum((1, 2)), e.valid.sum((1, 2))),
        ((e.auc * e.valid).sum((1, 2)), e.valid.sum((1, 2))),
        ((e.auc_pa * e.pa_valid).sum((1, 2)), e.pa_valid.sum((1, 2))),
    ]
    sums = np.column_stack([s for s, _ in per_sample + per_keypoint])
    counts = np.column_stack([c for _, c in per_sample + per_keypoint]).astype(np.float64)
    return sums, counts


def _comparison(values: list[dict[str, np.ndarray]]) -> dict:
    """The hold-still baseline's headline values and the model's ratios to them; null without a baseline."""
    if len(values) == 1:
        return {"baseline": None, "ratio_to_baseline": None}
    model, held = values
    return {
        "baseline": {"name": baseline.NAME} | {key: _num(held[key]) for key in COMPARED},
        "ratio_to_baseline": {key: _ratio(model[key], held[key]) for key in COMPARED},
    }


def _explain_nulls(null_reasons: dict, data: HandKeypoints, values: dict, no_baseline: str | None) -> None:
    """Add the reason of every null headline value and of a missing baseline to ``null_reasons``."""
    if data.angles is None:
        null_reasons["joint_angle_err_rad"] = "no finger-joint angles in the input (a keypoint file has keypoints only)"
    for key in HEADLINE:
        if not np.isfinite(values[key]):
            null_reasons.setdefault(key, "no valid entries (every keypoint masked or every sample invalid)")
    if no_baseline:
        null_reasons["baseline"] = no_baseline


def evaluate(
    source: str | os.PathLike | PredictionStore | HandKeypoints,
    *,
    bootstrap: int = 1000,
    seed: int = 0,
    name: str | None = None,
) -> dict:
    """Every metric of one input (a prediction store path / URL / object, a keypoint file ``*.npz``, or
    ``from_arrays(...)``) as the JSON summary ``hand-metrics --json`` prints."""
    return evaluate_keypoints(load(source), bootstrap=bootstrap, seed=seed, name=name)


def evaluate_keypoints(data: HandKeypoints, *, bootstrap: int = 1000, seed: int = 0, name: str | None = None) -> dict:
    """Every metric of ``data`` as a JSON-ready summary (distances in mm, ``None`` where undefined with its
    reason in ``null_reasons``), the hold-still baseline's beside them; see docs/hand-metrics.md."""
    m = data.valid.shape[0]
    invalid = _invalid_samples(data)
    no_baseline = baseline.why_no_hold_still(data, invalid)
    predictions = [data] if no_baseline else [data, baseline.hold_still(data)]
    with ThreadPoolExecutor(1) as pool:  # the KD-trees run beside the array work
        distances = pool.submit(_hand_object_distances, data, data.pred, _counted(data, invalid), invalid)
        errors = [_errors(p, invalid) for p in predictions]
        d_ho, d_ho_init, null_reasons = distances.result()
    stats = [_sample_sums(errors[0], d_ho, d_ho_init)]
    stats += [_sample_sums(e, np.full(m, np.nan), d_ho_init) for e in errors[1:]]  # the baseline: no d_h-o
    values = [_finish(sums.sum(0), counts.sum(0)) for sums, counts in stats]
    _explain_nulls(null_reasons, data, values[0], no_baseline)
    (sums, counts), e = stats[0], errors[0]
    ci = _bootstrap_ci(sums, counts, bootstrap, seed) if bootstrap > 0 else {}

    steps = (e.err * e.valid).sum((0, 2, 3)), e.valid.sum((0, 2, 3))
    wrist_steps = (e.err[..., 0] * e.valid[..., 0]).sum((0, 2)), e.valid[..., 0].sum((0, 2))
    n_frame = e.valid.sum(-1)
    summary = {"name": name, "input": data.source}
    summary |= {key: _num(values[0][key]) for key in HEADLINE}
    summary |= {
        "n_samples": int(m),
        "n_invalid": int(invalid.sum()),
        "n_excluded_keypoints": int(sum(data.excluded.values())),
        "excluded_by_reason": {reason: int(n) for reason, n in data.excluded.items()},
        "n_pa_excluded_frames": int(((n_frame > 0) & (n_frame < 3)).sum()),
        "ci95": {
            key: None if summary[key] is None or ci.get(key) is None else [_num(v) for v in ci[key]] for key in HEADLINE
        },
        "per_finger": {
            finger: _mean((e.err[..., s] * e.valid[..., s]).sum(), e.valid[..., s].sum())
            for finger, s in FINGER_KEYPOINTS.items()
        },
        "per_step": [_mean(t, c) for t, c in zip(*steps, strict=True)],
        "per_step_mwte": [_mean(t, c) for t, c in zip(*wrist_steps, strict=True)],
        "per_task": _groups(data.sample_task, sums, counts, invalid),
        "per_domain": _groups(data.sample_domain, sums, counts, invalid),
        "null_reasons": null_reasons,
        "pck": {
            "thresholds_mm": [_num(t) for t in THRESHOLDS_MM],
            "abs": [_num(p) for p in _pck_curve(e.err, e.valid)],
            "pa": [_num(p) for p in _pck_curve(e.err_pa, e.pa_valid)],
        },
        "bootstrap": {"n": int(bootstrap), "seed": int(seed)},
    }
    return summary | _comparison(values)
