"""The hold-still baseline: the state repeated over the chunk, scored like the model, and the ratio model / it."""

import numpy as np
import pytest
from tests.hand_metrics.conftest import jaas_chunks, store_arrays

from advdex_common import jaas
from advdex_common.predictions import write_predictions
from hand_metrics import evaluate, from_arrays, load
from hand_metrics.metrics import COMPARED

POSITION_AND_ANGLE_ERRORS = (
    "mpjpe_mm",
    "mpjpe_ra_mm",
    "pa_mpjpe_mm",
    "mwte_mm",
    "mwte_step1_mm",
    "mpjpe_kp_mean_mm",
    "joint_angle_err_rad",
)
WRISTS_X = np.isin(np.arange(108), [jaas.index_of("right.wrist.t.x"), jaas.index_of("left.wrist.t.x")])


def other_state(m: int) -> np.ndarray:
    """A state unlike the ground truth's first frame, so that holding it still has an error at every step."""
    return jaas_chunks(m, 1, seed=1)[:, 0]


def summary_of_store(tmp_path, **overrides) -> dict:
    return evaluate(write_predictions(tmp_path / "p.zarr", **store_arrays(**overrides)), bootstrap=0)


def test_a_perfect_model_has_ratio_0_on_the_position_and_angle_errors(tmp_path):
    gt = jaas_chunks()
    s = summary_of_store(tmp_path, pred=gt, gt=gt, state=other_state(len(gt)))
    assert s["baseline"]["name"] == "hold_still"
    for key in POSITION_AND_ANGLE_ERRORS:
        assert s["baseline"][key] > 0, key
        assert s["ratio_to_baseline"][key] == 0.0, key
    assert s["ratio_to_baseline"]["auc_0_50"] > 1  # higher is better: the model beats holding still


def test_a_model_that_holds_still_has_ratio_exactly_1(tmp_path):
    state = other_state(6)
    s = summary_of_store(tmp_path, pred=np.repeat(state[:, None], 3, axis=1), state=state)
    assert s["ratio_to_baseline"] == {key: 1.0 for key in COMPARED}
    assert {key: s[key] for key in COMPARED} == {key: v for key, v in s["baseline"].items() if key != "name"}


def test_hold_still_error_of_wrists_moving_1cm_per_step_is_the_mean_of_1_to_h_cm(tmp_path):
    m, h = 5, 4
    state = other_state(m)
    gt = state[:, None] + np.float32(0.01) * np.arange(1, h + 1)[:, None] * WRISTS_X  # both hands translate
    pred = gt + np.float32(0.002) * WRISTS_X  # 2 mm off at every step
    s = summary_of_store(tmp_path, m=m, h=h, pred=pred, gt=gt, state=state)
    held, ratio = s["baseline"], s["ratio_to_baseline"]
    assert held["mwte_mm"] == pytest.approx(10.0 * (h + 1) / 2, abs=1e-4)  # mean of 10, 20, 30, 40 mm
    assert held["mpjpe_mm"] == pytest.approx(25.0, abs=1e-4)  # every keypoint moves with its wrist
    assert held["mwte_step1_mm"] == pytest.approx(10.0, abs=1e-4)
    assert held["mpjpe_ra_mm"] == pytest.approx(0.0, abs=1e-4) and held["joint_angle_err_rad"] == 0.0
    assert ratio["mwte_mm"] == pytest.approx(2.0 / 25.0, abs=1e-6)
    assert ratio["mwte_step1_mm"] == pytest.approx(0.2, abs=1e-6)
    assert ratio["joint_angle_err_rad"] is None  # 0 / 0
    assert "d_ho_mm" not in held and "d_ho_init_mm" not in held  # holding still, d_h-o is d_h-o init


def test_the_keypoint_file_baseline_is_its_state_keypoints_repeated():
    gt = np.zeros((2, 3, 21, 3))
    gt[..., 2] = 0.01 * np.arange(1, 4)[:, None]  # the hand rises 1 cm per step from the state at 0
    s = evaluate(from_arrays(gt, gt, state_keypoints=np.zeros((2, 21, 3))), bootstrap=0)
    assert s["baseline"]["mpjpe_mm"] == pytest.approx(20.0) and s["baseline"]["mwte_step1_mm"] == pytest.approx(10.0)
    assert s["ratio_to_baseline"]["mpjpe_mm"] == 0.0
    assert s["baseline"]["joint_angle_err_rad"] is None and "baseline" not in s["null_reasons"]


def test_without_a_usable_state_the_baseline_is_null_with_its_reason(tmp_path):
    gt = np.zeros((2, 3, 21, 3))
    s = evaluate(from_arrays(gt, gt), bootstrap=0)
    assert s["baseline"] is None and s["ratio_to_baseline"] is None
    assert "no state" in s["null_reasons"]["baseline"]

    state = other_state(6)
    state[2, jaas.slice_of("left")] = 0.0  # masked in the state, observed in the chunk
    url = write_predictions(tmp_path / "p.zarr", **store_arrays(state=state))
    s = evaluate(url, bootstrap=0)
    assert s["baseline"] is None and "in 1 of 6 sample(s)" in s["null_reasons"]["baseline"]
    assert np.isnan(load(url).state[2, 1]).all()  # a masked state is no hand collapsed onto the origin
    assert s["mpjpe_mm"] is not None  # the model's metrics stand


def test_a_hand_masked_in_state_and_chunk_leaves_the_baseline(tmp_path):
    arrays = store_arrays(state=other_state(6))
    arrays["state"][:, jaas.slice_of("left")] = 0.0
    arrays["mask"][..., jaas.slice_of("left")] = False
    s = evaluate(write_predictions(tmp_path / "p.zarr", **arrays), bootstrap=0)
    assert s["baseline"] is not None and "baseline" not in s["null_reasons"]


def test_samples_the_model_gets_invalid_leave_the_baseline_too(tmp_path):
    state = other_state(6)
    pred = np.repeat(state[:, None], 3, axis=1)
    pred[0, 1, jaas.index_of("right.index.mcp.z")] = np.nan
    s = summary_of_store(tmp_path, pred=pred, state=state)
    assert s["n_invalid"] == 1 and s["ratio_to_baseline"]["mpjpe_mm"] == 1.0  # scored on the same 5 samples
