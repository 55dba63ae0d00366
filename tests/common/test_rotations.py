"""advdex_common.rotations against scipy's Rotation, plus round trips, batching and dtypes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from tests.common.rotation_samples import FUNCTION_IDS, FUNCTIONS, sample_inputs

from advdex_common import rotations as rot
from advdex_common.errors import InputError

ATOL = 1e-6
EXAMPLES = settings(max_examples=60, deadline=None)

coordinates = st.floats(-1.0, 1.0, allow_nan=False)
unit_vectors = (
    st.tuples(coordinates, coordinates, coordinates)
    .map(np.array)
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(lambda v: v / np.linalg.norm(v))
)
unit_quats = (
    st.tuples(coordinates, coordinates, coordinates, coordinates)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 1e-3)
    .map(lambda q: q / np.linalg.norm(q))
)


def _axis_angles(angles: st.SearchStrategy[float]) -> st.SearchStrategy[np.ndarray]:
    return st.builds(lambda axis, angle: axis * angle, unit_vectors, angles)


generic_axis_angles = _axis_angles(st.floats(0.0, math.pi))
near_pi_axis_angles = _axis_angles(st.floats(math.pi - 1e-7, math.pi))
near_zero_axis_angles = _axis_angles(st.floats(0.0, 1e-3))
axis_angles = st.one_of(generic_axis_angles, near_pi_axis_angles, near_zero_axis_angles)

angles = st.floats(-math.pi, math.pi)
generic_eulers = st.builds(
    lambda a, b, c: np.array([a, b, c]), angles, st.floats(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3), angles
)
lock_middle = st.builds(
    lambda sign, offset: sign * (math.pi / 2 - offset), st.sampled_from([-1.0, 1.0]), st.floats(0.0, 1e-7)
)
gimbal_lock_eulers = st.builds(lambda a, b, c: np.array([a, b, c]), angles, lock_middle, angles)
eulers = st.one_of(generic_eulers, gimbal_lock_eulers)

rotations = st.one_of(
    unit_quats.map(lambda q: Rotation.from_quat(q, scalar_first=True)),
    axis_angles.map(Rotation.from_rotvec),
    eulers.map(lambda e: Rotation.from_euler("XYZ", e)),
)


def _close(actual, expected, atol: float = ATOL) -> None:
    np.testing.assert_allclose(actual, expected, rtol=0, atol=atol)


def _close_rotvec(actual: np.ndarray, expected: np.ndarray) -> None:
    """At angle ~pi, v and -v are (within the tolerance) the same rotation, so either may come out."""
    if np.linalg.norm(expected) > math.pi - ATOL and np.abs(actual + expected).max() < ATOL:
        return
    _close(actual, expected)


def _close_up_to_sign(actual: np.ndarray, expected: np.ndarray) -> None:
    _close(actual if np.abs(actual - expected).max() < np.abs(actual + expected).max() else -actual, expected)


def _wrapped(angle_difference: np.ndarray) -> np.ndarray:
    return (angle_difference + math.pi) % (2 * math.pi) - math.pi


def _assert_proper_rotation(R: np.ndarray) -> None:
    _close(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape))
    _close(np.linalg.det(R), 1.0)


# ---- against scipy


@EXAMPLES
@given(axis_angles)
def test_axis_angle_to_matrix_matches_scipy(aa):
    _close(rot.axis_angle_to_matrix(aa), Rotation.from_rotvec(aa).as_matrix())


@EXAMPLES
@given(rotations)
def test_matrix_to_axis_angle_matches_scipy(r):
    aa = rot.matrix_to_axis_angle(r.as_matrix())
    assert np.linalg.norm(aa) <= math.pi + ATOL
    _close_rotvec(aa, r.as_rotvec())


@EXAMPLES
@given(unit_quats, st.floats(0.1, 10.0))
def test_quat_to_matrix_matches_scipy_and_normalises(q, scale):
    expected = Rotation.from_quat(q, scalar_first=True).as_matrix()
    _close(rot.quat_to_matrix(q), expected)
    _close(rot.quat_to_matrix(q * scale), expected)


@EXAMPLES
@given(rotations)
def test_matrix_to_quat_matches_scipy_with_w_nonnegative(r):
    q = rot.matrix_to_quat(r.as_matrix())
    assert q[0] >= 0
    _close(np.linalg.norm(q), 1.0)
    _close_up_to_sign(q, r.as_quat(scalar_first=True, canonical=True))


@EXAMPLES
@given(axis_angles)
def test_axis_angle_to_quat_matches_scipy(aa):
    _close(rot.axis_angle_to_quat(aa), Rotation.from_rotvec(aa).as_quat(scalar_first=True))


@pytest.mark.parametrize("angle", [0.0, 1e-8, 9.9e-4, 1.01e-3, 1.99e-3, 2.01e-3])
def test_small_angle_series_match_closed_forms_tightly(angle):
    aa = angle * np.array([0.6, -0.8, 0.0])
    r = Rotation.from_rotvec(aa)
    _close(rot.axis_angle_to_quat(aa), r.as_quat(scalar_first=True), atol=1e-15)
    _close(rot.quat_to_axis_angle(r.as_quat(scalar_first=True)), aa, atol=1e-15)


@EXAMPLES
@given(unit_quats)
def test_quat_to_axis_angle_matches_scipy(q):
    _close_rotvec(rot.quat_to_axis_angle(q), Rotation.from_quat(q, scalar_first=True).as_rotvec())


@EXAMPLES
@given(st.one_of(generic_eulers, gimbal_lock_eulers, st.tuples(*[st.floats(-7.0, 7.0)] * 3).map(np.array)))
def test_euler_xyz_to_matrix_matches_scipy_intrinsic(euler):
    _close(rot.euler_xyz_to_matrix(euler), Rotation.from_euler("XYZ", euler).as_matrix())


def test_euler_xyz_is_rx_ry_rz():
    a, b, c = 0.3, -0.7, 1.1
    product = Rotation.from_euler("x", a) * Rotation.from_euler("y", b) * Rotation.from_euler("z", c)
    _close(rot.euler_xyz_to_matrix(np.array([a, b, c])), product.as_matrix())


@EXAMPLES
@given(rotations)
def test_matrix_to_euler_xyz_matches_scipy_away_from_gimbal_lock(r):
    R = r.as_matrix()
    assume(abs(R[0, 2]) < math.cos(1e-3))  # R02 = sin(middle angle)
    _close(_wrapped(rot.matrix_to_euler_xyz(R) - r.as_euler("XYZ")), np.zeros(3))


@EXAMPLES
@given(axis_angles, eulers)
def test_axis_angle_euler_compositions(aa, euler):
    _close(rot.euler_xyz_to_matrix(rot.axis_angle_to_euler_xyz(aa)), Rotation.from_rotvec(aa).as_matrix())
    _close_rotvec(rot.euler_xyz_to_axis_angle(euler), Rotation.from_euler("XYZ", euler).as_rotvec())


# ---- 6D layout and decoding


def test_r6d_is_first_two_columns_column_major():
    R = Rotation.from_rotvec([0.4, -1.2, 0.9]).as_matrix()
    _close(rot.matrix_to_r6d(R), [R[0, 0], R[1, 0], R[2, 0], R[0, 1], R[1, 1], R[2, 1]])


@EXAMPLES
@given(st.tuples(*[st.floats(-5.0, 5.0)] * 6).map(np.array))
def test_r6d_of_noisy_vector_decodes_by_gram_schmidt(d6):
    a1, a2 = d6[:3], d6[3:]
    assume(np.linalg.norm(a1) > 1e-2 and np.linalg.norm(np.cross(a1, a2)) > 1e-2 * np.linalg.norm(a1))
    R = rot.r6d_to_matrix(d6)
    _assert_proper_rotation(R)
    _close(R[:, 0], a1 / np.linalg.norm(a1))
    assert R[:, 1] @ a2 > 0
    _close(R[:, 2] @ a2, 0.0)


# ---- round trips matrix -> form -> matrix, near pi and at gimbal lock included

ROUND_TRIPS = {
    "axis_angle": (rot.matrix_to_axis_angle, rot.axis_angle_to_matrix),
    "quat": (rot.matrix_to_quat, rot.quat_to_matrix),
    "r6d": (rot.matrix_to_r6d, rot.r6d_to_matrix),
    "euler_xyz": (rot.matrix_to_euler_xyz, rot.euler_xyz_to_matrix),
}


@pytest.mark.parametrize("form", ROUND_TRIPS)
@settings(max_examples=60, deadline=None)
@given(r=rotations)
def test_round_trip_reproduces_matrix(form, r):
    encode, decode = ROUND_TRIPS[form]
    encoded = encode(r.as_matrix())
    assert np.isfinite(encoded).all()
    _close(decode(encoded), r.as_matrix())


@settings(max_examples=60, deadline=None)
@given(gimbal_lock_eulers)
def test_gimbal_lock_decomposition_is_finite_in_range_and_reproduces_matrix(euler):
    R = Rotation.from_euler("XYZ", euler).as_matrix()
    decomposed = rot.matrix_to_euler_xyz(R)
    assert np.isfinite(decomposed).all()
    assert abs(decomposed[1]) <= math.pi / 2
    _close(rot.euler_xyz_to_matrix(decomposed), R)


@settings(max_examples=60, deadline=None)
@given(near_pi_axis_angles)
def test_near_pi_axis_angle_round_trip(aa):
    R = Rotation.from_rotvec(aa).as_matrix()
    back = rot.matrix_to_axis_angle(R)
    _close_rotvec(back, aa)
    _close(rot.axis_angle_to_matrix(back), R)


# ---- shapes, dtypes, numpy wrapping


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_batched_leading_shape_matches_one_at_a_time(fn, kind, out_trailing):
    shape = (2, 3, 4)
    x = sample_inputs(np.random.default_rng(0), shape)[kind]
    out = fn(x)
    assert out.shape == (*shape, *out_trailing)
    assert out.dtype == np.float64
    one_at_a_time = np.stack([fn(item) for item in x.reshape(-1, *x.shape[len(shape) :])])
    _close(out.reshape(one_at_a_time.shape), one_at_a_time, atol=1e-12)


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_float32_and_float64_dtypes(fn, kind, out_trailing):
    x64 = sample_inputs(np.random.default_rng(1), (5,))[kind]
    expected = fn(x64)
    assert isinstance(expected, np.ndarray) and expected.dtype == np.float64
    assert expected.shape == (5, *out_trailing)

    x32 = x64.astype(np.float32)
    out_numpy32 = fn(x32)
    assert isinstance(out_numpy32, np.ndarray) and out_numpy32.dtype == np.float32
    _close(out_numpy32, fn(x32.astype(np.float64)), atol=1e-6)


def test_wrong_trailing_shape_is_an_input_error():
    with pytest.raises(InputError, match=r"axis_angle_to_matrix: axis-angle must have shape \[\.\.\., 3\]"):
        rot.axis_angle_to_matrix(np.zeros((2, 4)))
    with pytest.raises(InputError, match=r"\[\.\.\., 3, 3\]"):
        rot.matrix_to_quat(np.zeros((3, 4)))
