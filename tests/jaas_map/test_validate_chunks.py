"""``jaas-map validate`` decodes every chunk and checks every float (``--quick``: metadata and chunk presence
only); every failure is exit 2 with one line naming the store, the array and the chunk or the first bad index."""

from __future__ import annotations

import numpy as np
import pytest
import zarr
from tests.common.test_store_integrity import chunk_file, flip, small_store
from tests.conftest import invoke

from jaas_map.cli import main


@pytest.fixture
def store_url(tmp_path) -> str:
    return small_store(tmp_path / "s.zarr")


def test_intact_store_validates(store_url):
    result = invoke(main, "validate", store_url)
    assert result.code == 0 and result.stdout.strip() == store_url


def test_inspect_prints_its_tables_on_stderr_unless_quiet(store_url):
    loud, quiet = invoke(main, "inspect", store_url), invoke(main, "inspect", "--quiet", store_url)
    assert loud.code == quiet.code == 0 and loud.stdout == quiet.stdout == f"{store_url}\n"
    assert "episodes" in loud.stderr and quiet.stderr == ""


def test_missing_chunk_fails_even_quick(store_url):
    chunk_file(store_url, "data/jaas").unlink()
    for args in (["validate"], ["validate", "--quick"], ["inspect"]):
        result = invoke(main, *args, store_url)
        assert result.one_line_error, result
        assert f"{store_url}: data/jaas chunk c/0/0 (rows 0-7) is missing" in result.stderr


def test_damaged_chunk_fails_full_validate_only(store_url):
    flip(chunk_file(store_url, "data/native"))
    assert invoke(main, "validate", "--quick", store_url).code == 0
    result = invoke(main, "validate", store_url)
    assert result.one_line_error and "data/native chunk c/0/0 (rows 0-7) cannot be decoded" in result.stderr


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_value_fails_naming_array_and_index(store_url, value):
    group = zarr.open_group(store_url, mode="a")
    jaas = group["data/jaas"][:]
    jaas[2, 5] = value
    group["data/jaas"][:] = jaas
    assert invoke(main, "validate", "--quick", store_url).code == 0
    result = invoke(main, "validate", store_url)
    assert result.one_line_error and f"data/jaas has {value} at index (2, 5)" in result.stderr
