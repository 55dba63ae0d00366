"""The perturbed execution of demonstrations (runner.perturb): offsets on active slots only, valid rotations,
seeded, and of the stated size and correlation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_common.rotations import axis_angle_to_matrix, matrix_to_r6d, r6d_to_matrix
from advdex_eval.runner.perturb import Perturbation, Perturber

RIGHT = jaas.mask_of("right")


def rows(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = rng.normal(size=(n, jaas.JAAS_DIM))
    out[:, jaas.WRIST_R6D] = matrix_to_r6d(axis_angle_to_matrix(rng.normal(size=(n, 3))))
    return out


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(0.1, 5.0))
def test_only_active_slots_move_and_wrist_rotations_stay_rotations(seed, scale):
    clean = rows(6, seed)
    moved = Perturber(Perturbation(scale), seed)(clean, RIGHT)
    assert np.array_equal(moved[:, ~RIGHT], clean[:, ~RIGHT])
    assert not np.allclose(moved[:, RIGHT], clean[:, RIGHT])
    R = r6d_to_matrix(moved[:, jaas.WRIST_R6D])
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-9)
    assert np.allclose(matrix_to_r6d(R), moved[:, jaas.WRIST_R6D], atol=1e-9)  # already orthonormal columns


def test_offsets_are_seeded_and_have_the_stated_size_and_correlation():
    settings_ = Perturbation(2.0)
    clean = np.zeros((20000, jaas.JAAS_DIM))
    clean[:, jaas.WRIST_R6D] = matrix_to_r6d(np.eye(3))
    mask = jaas.mask_of("right.wrist.t", "right.index")
    offsets = Perturber(settings_, 7)(clean, mask)[:, jaas.WRIST_T]
    assert np.array_equal(offsets, Perturber(settings_, 7)(clean, mask)[:, jaas.WRIST_T])
    assert not np.array_equal(offsets, Perturber(settings_, 8)(clean, mask)[:, jaas.WRIST_T])
    assert offsets.std(0) == pytest.approx([2 * settings_.wrist_m] * 3, rel=0.15)
    lag1 = [np.corrcoef(offsets[1:, k], offsets[:-1, k])[0, 1] for k in range(3)]
    assert lag1 == pytest.approx([settings_.correlation] * 3, abs=0.03)


def test_bad_settings_are_refused():
    for scale in (-1.0, float("nan")):
        with pytest.raises(InputError, match="--perturb"):
            Perturbation(scale)
    with pytest.raises(InputError, match="correlation"):
        Perturbation(1.0, correlation=1.0)
