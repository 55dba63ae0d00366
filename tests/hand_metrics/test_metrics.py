"""hand_metrics on hand-made cases with known answers."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hand_metrics import HEADLINE, evaluate, from_arrays


def hands(m=6, h=4, seed=0):
    """(m, h, 21, 3) random keypoints in metres, about a hand's size."""
    return np.random.default_rng(seed).normal(scale=0.05, size=(m, h, 21, 3))


def test_shift_of_10mm_gives_mpjpe_and_mwte_10():
    gt = hands()
    s = evaluate(from_arrays(gt + [0.006, 0.0, 0.008], gt), bootstrap=0)
    for key in ("mpjpe_mm", "mwte_mm", "mwte_step1_mm", "mpjpe_kp_mean_mm"):
        assert s[key] == pytest.approx(10.0)
    assert s["mpjpe_ra_mm"] == pytest.approx(0.0, abs=1e-9)
    assert s["pa_mpjpe_mm"] == pytest.approx(0.0, abs=1e-6)
    assert s["per_step"] == pytest.approx([10.0] * 4)
    assert s["per_step_mwte"] == pytest.approx([10.0] * 4)
    assert s["per_finger"] == pytest.approx({f: 10.0 for f in ("thumb", "index", "middle", "ring", "pinky")})
    assert s["n_samples"] == 6 and s["n_invalid"] == 0 and s["n_excluded_keypoints"] == 0
    # PCK: every error is 10 mm, so PCK steps from 0 to 1 at the first threshold >= 10 mm
    thresholds = np.linspace(0, 50, 100)
    assert s["auc_0_50"] == pytest.approx(np.trapezoid((thresholds >= 10).astype(float), thresholds) / 50)
    assert s["auc_0_50_pa"] == pytest.approx(1.0)


def test_rotated_scaled_moved_copy_gives_pa_mpjpe_0():
    gt = hands(m=3, h=5)
    rotations = Rotation.random(15, random_state=1).as_matrix().reshape(3, 5, 3, 3)
    pred = 1.7 * np.einsum("mhij,mhkj->mhki", rotations, gt) + 0.3
    s = evaluate(from_arrays(pred, gt), bootstrap=0)
    assert s["pa_mpjpe_mm"] == pytest.approx(0.0, abs=1e-6)
    assert s["auc_0_50_pa"] == pytest.approx(1.0)
    assert s["mpjpe_mm"] > 10


def test_root_relative_ignores_the_wrist_translation_only():
    gt = hands(m=2, h=3)
    pred = gt.copy()
    pred[..., 0, :] += [0.01, 0.0, 0.0]  # only the wrist moves: 20 keypoints are 10 mm off after subtracting it
    s = evaluate(from_arrays(pred, gt), bootstrap=0)
    assert s["mwte_mm"] == pytest.approx(10.0)
    assert s["mpjpe_mm"] == pytest.approx(10.0 / 21)
    assert s["mpjpe_ra_mm"] == pytest.approx(10.0 * 20 / 21)


def test_d_ho_matches_brute_force_on_random_clouds_with_padding():
    gt = hands(m=5, h=3)
    pred = gt + 0.004
    objects = np.random.default_rng(9).normal(scale=0.05, size=(5, 300, 3))
    objects[1, 100:] = np.nan  # padding rows
    state = gt[:, 0] - 0.01
    s = evaluate(from_arrays(pred, gt, object_points=objects, state_keypoints=state), bootstrap=0)

    def brute(points, cloud):
        cloud = cloud[np.isfinite(cloud).all(-1)]
        return 1000 * np.linalg.norm(points[:, None] - cloud[None], axis=-1).min()

    fingers = pred[:, :, 1:].reshape(5, -1, 3)
    assert s["d_ho_mm"] == pytest.approx(np.mean([brute(fingers[i], objects[i]) for i in range(5)]))
    assert s["d_ho_init_mm"] == pytest.approx(np.mean([brute(state[i, 1:], objects[i]) for i in range(5)]))


def test_d_ho_exact_on_a_two_point_object():
    gt = np.zeros((1, 2, 21, 3))
    gt[0, :, 1:, 0] = np.linspace(0.05, 0.24, 20)  # fingers along x every 10 mm, wrist at the origin
    gt[0, 1, 1:, 1] = 0.05
    objects = np.array([[[-0.003, 0.0, 0.0], [0.1, 0.0, 0.04]]])  # 3 mm from the wrist, 40 mm from a finger
    state = gt[:, 0] + [0.0, 0.0, -0.0224]
    s = evaluate(from_arrays(gt, gt, object_points=objects, state_keypoints=state), bootstrap=0)
    assert s["d_ho_mm"] == pytest.approx(40.0)
    assert s["d_ho_init_mm"] == pytest.approx(np.hypot(53.0, 22.4))  # first finger keypoint to the first point


def test_missing_object_points_give_null_d_ho_with_reason_and_the_rest():
    gt = hands()
    s = evaluate(from_arrays(gt, gt), bootstrap=50)
    assert s["d_ho_mm"] is None and s["d_ho_init_mm"] is None
    assert "object point cloud" in s["null_reasons"]["d_ho_mm"]
    assert s["ci95"]["d_ho_mm"] is None
    assert s["mpjpe_mm"] == 0.0 and s["ci95"]["mpjpe_mm"] == [0.0, 0.0]


def test_masked_keypoints_are_excluded_and_counted():
    gt = hands(m=4, h=3)
    pred = gt + [0.01, 0.0, 0.0]
    valid = np.ones((4, 3, 21), bool)
    valid[0, :, 5:9] = False  # index finger of sample 0
    pred[0, :, 5:9] = 99.0  # far off (and far from the origin): masked, so neither counted nor checked
    s = evaluate(from_arrays(pred, gt, valid=valid), bootstrap=0)
    assert s["mpjpe_mm"] == pytest.approx(10.0)
    assert s["n_excluded_keypoints"] == 12 and s["excluded_by_reason"] == {"not_valid": 12}


def test_frames_with_fewer_than_3_valid_keypoints_leave_the_pa_metrics():
    gt = hands(m=2, h=2)
    pred = gt + 0.01
    valid = np.ones((2, 2, 21), bool)
    valid[1, 0, 2:] = False  # 2 keypoints left in one frame
    pred[1, 0, :2] += 1.0
    s = evaluate(from_arrays(pred, gt, valid=valid), bootstrap=0)
    assert s["n_pa_excluded_frames"] == 1
    assert s["pa_mpjpe_mm"] == pytest.approx(0.0, abs=1e-6)


def test_non_finite_predictions_are_counted_invalid_and_left_out():
    gt = hands(m=3, h=2)
    pred = gt + [0.0, 0.01, 0.0]
    pred[1, 1, 4, 2] = np.nan
    pred[2, 0, 7] = np.inf
    valid = np.ones((3, 2, 21), bool)
    valid[2, 0, 7] = False  # a masked Inf is no failure
    pred[0] += 1.0  # a wild but finite prediction of sample 0: counts
    s = evaluate(from_arrays(pred, gt, valid=valid), bootstrap=20)
    assert s["n_invalid"] == 1
    assert s["mwte_mm"] == pytest.approx((np.linalg.norm([1.0, 1.01, 1.0]) * 1000 * 2 + 10 * 2) / 4)


def test_every_sample_invalid_gives_nulls_with_reasons():
    gt = hands(m=2, h=2)
    s = evaluate(from_arrays(np.full_like(gt, np.nan), gt), bootstrap=10)
    assert s["n_invalid"] == 2
    assert all(s[key] is None and s["ci95"][key] is None for key in HEADLINE)
    assert set(s["null_reasons"]) == {*HEADLINE, "baseline"}  # baseline: no state in the input


def test_bootstrap_is_seeded_and_brackets_the_value():
    gt = hands(m=40, h=3, seed=3)
    pred = gt + np.random.default_rng(4).normal(scale=0.01, size=gt.shape)
    data = from_arrays(pred, gt)
    a, b = evaluate(data, bootstrap=200, seed=7), evaluate(data, bootstrap=200, seed=7)
    assert a["ci95"] == b["ci95"] and a["ci95"] != evaluate(data, bootstrap=200, seed=8)["ci95"]
    for key in ("mpjpe_mm", "pa_mpjpe_mm", "mwte_mm", "auc_0_50", "mpjpe_kp_mean_mm"):
        low, high = a["ci95"][key]
        assert low < a[key] < high
    assert all(v is None for v in evaluate(data, bootstrap=0)["ci95"].values())


def test_per_task_and_per_domain_breakdowns():
    gt = hands(m=4, h=2)
    pred = gt + np.array([0.01, 0.01, 0.02, 0.02])[:, None, None, None] * [1, 0, 0]
    s = evaluate(from_arrays(pred, gt, sample_task=list("aabb"), sample_domain=list("xyxy")), bootstrap=0)
    assert s["per_task"]["a"]["mpjpe_mm"] == pytest.approx(10.0)
    assert s["per_task"]["b"]["mpjpe_mm"] == pytest.approx(20.0)
    assert s["per_domain"]["x"]["mwte_mm"] == pytest.approx(15.0) and s["per_domain"]["y"]["n_samples"] == 2
