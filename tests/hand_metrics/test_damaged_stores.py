"""hand-metrics refuses a damaged prediction store (missing or undecodable chunk, NaN ground truth, strings for
numbers, no sample) with exit 2 and one line naming the store and the array, never a traceback or a score."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tests.common.test_store_integrity import flip, truncate
from tests.conftest import invoke
from tests.hand_metrics.conftest import store_arrays

from advdex_common.predictions import write_predictions
from hand_metrics.cli import main


@pytest.fixture
def store_url(tmp_path) -> str:
    return write_predictions(tmp_path / "p.zarr", **store_arrays())


def metrics(url: str):
    return invoke(main, url, "--bootstrap", "0", "--json", "--quiet")


def test_intact_store_scores(store_url):
    assert metrics(store_url).code == 0


@pytest.mark.parametrize("array", ["data/gt", "data/pred", "data/mask", "meta/sample_frame"])
def test_deleted_chunk(store_url, array):
    chunk = next(p for p in (Path(store_url) / array / "c").rglob("*") if p.is_file())
    chunk.unlink()
    result = metrics(store_url)
    assert result.one_line_error and f"{store_url}: {array} chunk" in result.stderr and "is missing" in result.stderr


@pytest.mark.parametrize("damage", [flip, truncate])
def test_undecodable_chunk(store_url, damage):
    damage(Path(store_url) / "data/gt/c/0/0/0")
    result = metrics(store_url)
    assert result.one_line_error and f"{store_url}: data/gt chunk c/0/0/0" in result.stderr
    assert "cannot be decoded" in result.stderr


def test_nan_ground_truth(tmp_path):
    gt = store_arrays()["gt"]
    gt[4, 1, 0] = np.nan  # the right wrist's x, in a valid frame: all 21 keypoints of that hand hang off it
    url = write_predictions(tmp_path / "p.zarr", **store_arrays(gt=gt))
    result = metrics(url)
    assert result.one_line_error and f"{url}: gt has 21 non-finite valid keypoint(s)" in result.stderr


def test_strings_for_predictions(tmp_path):
    import zarr

    url = write_predictions(tmp_path / "p.zarr", **store_arrays())
    group = zarr.open_group(url, mode="a")
    del group["data/pred"]
    group.create_array("data/pred", shape=(6, 3, 108), dtype=str)[:] = np.full((6, 3, 108), "x")
    result = metrics(url)
    assert result.one_line_error and "data/pred must be floating point" in result.stderr


def test_empty_store(tmp_path):
    url = write_predictions(tmp_path / "p.zarr", **store_arrays(m=6))
    import zarr

    group = zarr.open_group(url, mode="a")
    for name in ("data/pred", "data/gt", "data/mask", "data/state", "meta/sample_episode", "meta/sample_frame"):
        group[name].resize((0, *group[name].shape[1:]))
    result = metrics(url)
    assert result.one_line_error and "holds no predicted sample" in result.stderr
