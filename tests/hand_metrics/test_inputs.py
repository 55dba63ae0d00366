"""Inputs: keypoint files, prediction stores (write / open / validate) and the JAAS path's keypoints."""

import re

import numpy as np
import pytest
import zarr
from tests.hand_metrics.conftest import jaas_chunks, store_arrays

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_common.kinematics import jaas_keypoints, keypoint_mask
from advdex_common.predictions import open_predictions, write_predictions
from hand_metrics import evaluate, from_arrays, load


def test_write_and_open_round_trip_with_extensions(tmp_path):
    arrays = store_arrays(object_points=np.zeros((6, 5, 3)), sample_task=["a", "b"] * 3, sample_domain=["d"] * 6)
    url = write_predictions(tmp_path / "p.zarr", **arrays)
    store = open_predictions(url)
    assert len(store) == 6 and store.horizon == 3
    np.testing.assert_array_equal(store.pred, arrays["pred"])
    assert store.sample_task.tolist() == ["a", "b"] * 3 and store.source_store == "demo.zarr"
    assert store.object_points.shape == (6, 5, 3) and store.checkpoint == "ckpt"
    assert [p.name for p in tmp_path.iterdir()] == ["p.zarr"]  # no temporary sibling left
    with pytest.raises(InputError, match="exists; pass --overwrite"):
        write_predictions(url, **arrays)
    write_predictions(url, **arrays | {"checkpoint": "other", "sample_domain": None}, overwrite=True)
    assert open_predictions(url).checkpoint == "other" and open_predictions(url).sample_domain is None


@pytest.mark.parametrize("url", ["memory://hm/p.zarr", "ZIP"])
def test_fsspec_urls_and_zip_stores(tmp_path, url):
    url = str(tmp_path / "p.zarr.zip") if url == "ZIP" else url
    write_predictions(url, **store_arrays(), overwrite=True)
    np.testing.assert_array_equal(open_predictions(url).mask, store_arrays()["mask"])


def _corrupt(tmp_path, **attrs):
    url = write_predictions(tmp_path / "p.zarr", **store_arrays())
    group = zarr.open_group(url, mode="r+")
    group.attrs.update(attrs)
    return url


@pytest.mark.parametrize(
    ("attrs", "message"),
    [
        ({"jaas_version": 2}, "JAAS version 2 is unknown"),
        ({"version": 7}, "version 7 is unknown"),
        ({"format": "jaas-store"}, "expected 'jaas-predictions'"),
    ],
)
def test_unknown_versions_and_formats_are_refused(tmp_path, attrs, message):
    with pytest.raises(InputError, match=message):
        open_predictions(_corrupt(tmp_path, **attrs))


def test_bad_store_arrays_are_refused(tmp_path):
    with pytest.raises(InputError, match="data/gt must have shape"):
        write_predictions(tmp_path / "a.zarr", **store_arrays(gt=jaas_chunks(6, 4)))
    with pytest.raises(InputError, match="data/mask must be bool"):
        write_predictions(tmp_path / "b.zarr", **store_arrays(mask=np.ones((6, 3, 108))))
    url = write_predictions(tmp_path / "c.zarr", **store_arrays())
    del zarr.open_group(url, mode="r+")["data/state"]
    with pytest.raises(InputError, match="missing required array"):
        open_predictions(url)
    with pytest.raises(InputError, match="no such prediction store"):
        open_predictions(tmp_path / "nothing.zarr")


def test_store_keypoints_are_the_forward_kinematics_with_the_chain_mask(tmp_path):
    arrays = store_arrays()
    mask = arrays["mask"]
    mask[:, :, jaas.slice_of("left")] = False  # left hand absent
    mask[0, :, jaas.slice_of("right.index.pip")] = False  # index2 stays, index3 and tip leave
    url = write_predictions(tmp_path / "p.zarr", **arrays | {"mask": mask})
    data = load(url)
    assert data.excluded == {"hand_absent": 6 * 3 * 21, "masked_chain": 3 * 2}
    np.testing.assert_allclose(data.pred, jaas_keypoints(arrays["pred"].astype(np.float64)), atol=1e-6)
    right = keypoint_mask(mask)[:, :, 0]
    direct = from_arrays(
        jaas_keypoints(arrays["pred"].astype(np.float64))[:, :, 0],
        jaas_keypoints(arrays["gt"].astype(np.float64))[:, :, 0],
        valid=right,
    )
    a, b = evaluate(data, bootstrap=0), evaluate(direct, bootstrap=0)
    for key in ("mpjpe_mm", "mpjpe_ra_mm", "pa_mpjpe_mm", "mwte_mm", "auc_0_50"):
        assert a[key] == pytest.approx(b[key], abs=1e-4)
    assert a["mwte_mm"] == pytest.approx(10.0, abs=1e-3)
    assert a["n_excluded_keypoints"] == 6 * 3 * 21 + 6


def test_store_joint_angle_error_is_the_wrapped_mean_over_active_finger_slots(tmp_path):
    arrays = store_arrays()
    fingers = jaas.mask_of(*(f"{hand}.{finger}" for hand in jaas.HANDS for finger in jaas.FINGERS))
    pred = arrays["gt"] + np.float32(0.1) * fingers
    pred[..., jaas.index_of("right.index.pip.z")] += 2 * np.pi  # the same rotation: still 0.1 off
    masked = jaas.index_of("left.thumb.ip.x")
    pred[..., masked] += 1.0
    arrays["mask"][..., masked] = False  # not counted
    s = evaluate(write_predictions(tmp_path / "p.zarr", **arrays | {"pred": pred}), bootstrap=0)
    assert s["joint_angle_err_rad"] == pytest.approx(0.1, abs=1e-5)
    assert s["ci95"]["joint_angle_err_rad"] is None and s["per_task"] is None


def test_store_d_ho_is_the_minimum_over_both_hands(tmp_path):
    arrays = store_arrays(m=2, h=2)
    fingers = jaas_keypoints(arrays["pred"].astype(np.float64))[:, :, :, 1:]  # (m, h, 2, 20, 3)
    objects = fingers[:, 1, 1, 3][:, None] + [[0.0, 0.0, 0.005]]  # 5 mm above a left-hand keypoint
    url = write_predictions(tmp_path / "p.zarr", **arrays | {"object_points": objects})
    s = evaluate(url, bootstrap=0)
    expected = [1000 * np.linalg.norm(fingers[i].reshape(-1, 3) - objects[i], axis=-1).min() for i in range(2)]
    assert max(expected) <= 5.0 + 1e-3
    assert s["d_ho_mm"] == pytest.approx(np.mean(expected), abs=1e-3)
    assert s["d_ho_init_mm"] is not None


def test_keypoint_file_errors(tmp_path):
    gt = np.zeros((3, 4, 21, 3))
    cases = {
        "pred and gt horizons (H) disagree": dict(pred=np.zeros((3, 5, 21, 3)), gt=gt),
        "pred must have shape": dict(pred=np.zeros((3, 4, 20, 3)), gt=gt),
        "pred and gt keypoint counts disagree": dict(pred=gt, gt=np.zeros((3, 4, 20, 3))),
        "pred and gt sample counts": dict(pred=gt, gt=np.zeros((2, 4, 21, 3))),
        "valid must be bool": dict(pred=gt, gt=gt, valid=np.ones((3, 4, 20), bool)),
        "object_points must have shape": dict(pred=gt, gt=gt, object_points=np.zeros((3, 5))),
        "state_keypoints must have shape": dict(pred=gt, gt=gt, state_keypoints=np.zeros((3, 4, 21, 3))),
        "expected metres": dict(pred=gt + 100.0, gt=gt + 100.0),
        "gt has 1 non-finite": dict(pred=gt, gt=gt.copy()),
        "has no gt": dict(pred=gt),
        "no samples to evaluate": dict(pred=gt[:0], gt=gt[:0]),
    }
    cases["gt has 1 non-finite"]["gt"][0, 0, 0, 0] = np.nan
    for message, arrays in cases.items():
        path = tmp_path / "k.npz"
        np.savez(path, **arrays)
        with pytest.raises(InputError, match=re.escape(message)):
            load(path)
    np.savez(path, pred=gt, gt=gt, object_points=np.full((3, 2, 3), 2500.0))
    with pytest.raises(InputError, match="object_points has points up to 4330.1 m .* expected metres"):
        load(path)
    path.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a readable .npz file"):
        load(path)
