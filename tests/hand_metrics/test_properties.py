"""Property tests: sample order, identical inputs, and Procrustes never worse than root-relative in RMS."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hand_metrics import HEADLINE, evaluate, from_arrays
from hand_metrics.procrustes import align

coords = st.floats(-0.3, 0.3, allow_nan=False, width=64)


@st.composite
def cases(draw):
    m, h = draw(st.integers(1, 5)), draw(st.integers(1, 3))
    gt = draw(arrays(np.float64, (m, h, 21, 3), elements=coords))
    pred = draw(arrays(np.float64, (m, h, 21, 3), elements=coords))
    valid = draw(arrays(bool, (m, h, 21)))
    objects = draw(arrays(np.float64, (m, 4, 3), elements=coords))
    return pred, gt, valid, objects


def _headline(s):
    return [s[key] for key in HEADLINE] + s["per_step"] + list(s["per_finger"].values())


@settings(max_examples=25, deadline=None)
@given(cases(), st.randoms(use_true_random=False))
def test_metrics_do_not_depend_on_sample_order(case, random):
    pred, gt, valid, objects = case
    order = list(range(len(pred)))
    random.shuffle(order)
    a = evaluate(from_arrays(pred, gt, valid=valid, object_points=objects), bootstrap=0)
    b = evaluate(from_arrays(pred[order], gt[order], valid=valid[order], object_points=objects[order]), bootstrap=0)
    np.testing.assert_allclose(np.array(_headline(a), float), np.array(_headline(b), float), rtol=1e-9, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(cases())
def test_identical_inputs_give_zero_error(case):
    _, gt, valid, _ = case
    s = evaluate(from_arrays(gt, gt, valid=valid), bootstrap=0)
    for key in ("mpjpe_mm", "mpjpe_ra_mm", "mwte_mm", "mpjpe_kp_mean_mm"):
        assert s[key] in (0.0, None)
    assert s["pa_mpjpe_mm"] is None or s["pa_mpjpe_mm"] < 1e-6


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.float64, (4, 21, 3), elements=coords),
    arrays(np.float64, (4, 21, 3), elements=coords),
    arrays(bool, (4, 21)),
)
def test_procrustes_rms_never_above_root_relative_rms(pred, gt, valid):
    valid[:, :3] = True  # the wrist and >= 3 keypoints in every frame
    aligned = align(pred, gt, valid)
    pa = np.sqrt((np.sum((aligned - gt) ** 2, -1) * valid).sum(-1) / valid.sum(-1))
    relative = (pred - pred[:, :1]) - (gt - gt[:, :1])
    ra = np.sqrt((np.sum(relative**2, -1) * valid).sum(-1) / valid.sum(-1))
    assert np.all(pa <= ra + 1e-9)
