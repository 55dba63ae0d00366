"""hand_metrics against an independent reimplementation written from the FreiHAND / DexYCB definitions
(docs/hand-metrics.md, "Metrics"), deliberately plain: loops over keypoints and frames, no shared code."""

import numpy as np
import pytest

from hand_metrics import evaluate, from_arrays

THRESHOLDS = np.linspace(0.0, 50.0, 100)  # mm, 100 steps


def reference_kp_mean_and_auc(pred_mm, gt_mm, valid):
    """Per keypoint: its mean error and its PCK curve over all its valid frames; then the mean over keypoints;
    AUC = trapezoid area under the mean PCK curve / the threshold span."""
    kp_means, curves = [], []
    for k in range(pred_mm.shape[-2]):
        pairs = zip(
            pred_mm[..., k, :].reshape(-1, 3), gt_mm[..., k, :].reshape(-1, 3), valid[..., k].ravel(), strict=True
        )
        errors = np.array([np.sqrt(np.sum((p - g) ** 2)) for p, g, v in pairs if v])
        if not len(errors):
            continue
        kp_means.append(errors.mean())
        curves.append([np.mean(errors <= t) for t in THRESHOLDS])
    pck = np.mean(curves, axis=0)
    return float(np.mean(kp_means)), float(np.trapezoid(pck, THRESHOLDS) / (THRESHOLDS[-1] - THRESHOLDS[0]))


def reference_procrustes(x, y):
    """Aligned x (K, 3) to y: orthogonal Procrustes on centred points, scale = trace(S D) / |x|^2, det fix."""
    xc, yc = x - x.mean(0), y - y.mean(0)
    u, sigma, vt = np.linalg.svd(yc.T @ xc)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ d @ vt
    scale = np.trace(np.diag(sigma) @ d) / np.sum(xc**2)
    return (scale * (rotation @ xc.T)).T + y.mean(0)


@pytest.fixture
def case():
    rng = np.random.default_rng(11)
    gt = rng.normal(scale=0.05, size=(30, 4, 21, 3))
    noise = rng.gamma(2.0, 0.006, size=(30, 4, 21, 1)) * rng.normal(size=(30, 4, 21, 3))
    valid = rng.random((30, 4, 21)) > 0.15
    valid[:, :, 0] = True  # keep >= 3 keypoints per frame
    valid[:, :, 1:3] = True
    return gt + noise, gt, valid


def test_kp_mean_and_auc_match_the_reference(case):
    pred, gt, valid = case
    s = evaluate(from_arrays(pred, gt, valid=valid), bootstrap=0)
    kp_mean, auc = reference_kp_mean_and_auc(1000 * pred, 1000 * gt, valid)
    assert s["mpjpe_kp_mean_mm"] == pytest.approx(kp_mean, abs=1e-5)
    assert s["auc_0_50"] == pytest.approx(auc, abs=1e-5)
    errors = np.linalg.norm(1000 * (pred - gt), axis=-1)
    pck_20mm = np.mean([np.mean(errors[..., k][valid[..., k]] <= THRESHOLDS[40]) for k in range(21)])
    assert s["pck"]["abs"][40] == pytest.approx(pck_20mm, abs=1e-5)
    assert s["mpjpe_mm"] == pytest.approx(errors[valid].mean(), abs=1e-5)  # the issue's: mean over all valid entries


def test_procrustes_variants_match_the_reference(case):
    pred, gt, valid = case
    s = evaluate(from_arrays(pred, gt, valid=valid), bootstrap=0)
    aligned = np.zeros_like(pred)
    for m in range(pred.shape[0]):
        for h in range(pred.shape[1]):
            v = valid[m, h]
            aligned[m, h, v] = reference_procrustes(pred[m, h, v], gt[m, h, v])
    kp_mean, auc = reference_kp_mean_and_auc(1000 * aligned, 1000 * gt, valid)
    assert s["auc_0_50_pa"] == pytest.approx(auc, abs=1e-5)
    pa = np.linalg.norm(aligned - gt, axis=-1)[valid].mean()
    assert s["pa_mpjpe_mm"] == pytest.approx(1000 * pa, abs=1e-5)
    ra = np.linalg.norm((pred - pred[..., :1, :]) - (gt - gt[..., :1, :]), axis=-1)[valid].mean()
    assert s["mpjpe_ra_mm"] == pytest.approx(1000 * ra, abs=1e-5)
