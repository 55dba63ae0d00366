"""masked_stats against numpy on the masked values of each dimension."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from advdex_common.errors import InputError
from advdex_common.store import masked_stats
from advdex_common.store.stats import tail_quantile


def reference(x: np.ndarray, mask: np.ndarray) -> dict:
    out = {key: [] for key in ("mean", "std", "min", "max", "q01", "q99", "count")}
    for j in range(x.shape[1]):
        v = x[mask[:, j], j]
        out["count"].append(len(v))
        values = (
            (
                np.mean(v, dtype=np.float64),
                np.std(v.astype(np.float64)),
                v.min(),
                v.max(),
                *np.quantile(v, [0.01, 0.99]),
            )
            if len(v)
            else (None,) * 6
        )
        for key, value in zip(("mean", "std", "min", "max", "q01", "q99"), values, strict=True):
            out[key].append(value)
    return out


def assert_matches(got: dict, want: dict) -> None:
    assert got["count"] == want["count"]
    for key in ("mean", "std", "min", "max", "q01", "q99"):
        for j, (g, w) in enumerate(zip(got[key], want[key], strict=True)):
            if w is None:
                assert g is None, (key, j)
            else:
                assert g == pytest.approx(float(w), rel=1e-5, abs=1e-6), (key, j)


def test_matches_numpy_with_partial_and_empty_dimensions():
    rng = np.random.default_rng(0)
    x = (rng.standard_normal((20_000, 108)) * rng.uniform(0.01, 5, 108) + rng.uniform(-3, 3, 108)).astype(np.float32)
    mask = np.ones(x.shape, bool)
    mask[:, 54:] = False  # left hand absent
    mask[:7_000, 10:20] = False  # partially observed
    mask[:, 100] = rng.random(20_000) < 0.01
    got = masked_stats(x, mask)
    assert_matches(got, reference(x, mask))
    assert got["mean"][60] is None and got["count"][60] == 0
    json.dumps(got, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 40).flatmap(
        lambda n: st.tuples(
            arrays(np.float32, (n, 3), elements=st.floats(-1e3, 1e3, width=32)), arrays(np.bool_, (n, 3))
        )
    )
)
def test_matches_numpy_on_random_arrays(data):
    x, mask = data
    assert_matches(masked_stats(x, mask), reference(x, mask))


def test_shape_mismatch_is_an_input_error():
    with pytest.raises(InputError, match="must both be"):
        masked_stats(np.zeros((4, 108), np.float32), np.zeros((4, 107), bool))


@pytest.mark.parametrize("kind", ["normal", "sorted", "constant", "ties", "sine", "outliers"])
@pytest.mark.parametrize("n", [1, 2, 999, 70_000, 300_001])
def test_tail_quantile_is_numpy_quantile(kind, n):
    rng = np.random.default_rng(n)
    v = {
        "normal": rng.standard_normal(n),
        "sorted": np.sort(rng.standard_normal(n))[::-1],
        "constant": np.full(n, 3.0),
        "ties": rng.integers(0, 4, n).astype(float),
        "sine": np.sin(np.arange(n) / 50.0),
        "outliers": np.where(rng.random(n) < 0.02, 1e6, rng.standard_normal(n)),
    }[kind].astype(np.float32)
    for q in (0.0, 0.01, 0.5, 0.99, 1.0):
        assert tail_quantile(v, q) == pytest.approx(float(np.quantile(v, q)), rel=1e-6, abs=1e-7)
