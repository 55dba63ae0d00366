"""advdex_common.rotations against scipy's Rotation, plus round trips, batching, dtypes and gradients."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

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


def _sample_inputs(rng: np.random.Generator, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    return {
        "axis_angle": rng.normal(size=(*shape, 3)),
        "quat": rng.normal(size=(*shape, 4)),
        "matrix": Rotation.random(math.prod(shape), random_state=rng).as_matrix().reshape(*shape, 3, 3),
        "r6d": rng.normal(size=(*shape, 6)),
        "euler_xyz": rng.uniform(-math.pi, math.pi, size=(*shape, 3)) * [1, 0.5, 1],
    }


FUNCTIONS = [
    (rot.axis_angle_to_matrix, "axis_angle", (3, 3)),
    (rot.matrix_to_axis_angle, "matrix", (3,)),
    (rot.quat_to_matrix, "quat", (3, 3)),
    (rot.matrix_to_quat, "matrix", (4,)),
    (rot.axis_angle_to_quat, "axis_angle", (4,)),
    (rot.quat_to_axis_angle, "quat", (3,)),
    (rot.matrix_to_r6d, "matrix", (6,)),
    (rot.r6d_to_matrix, "r6d", (3, 3)),
    (rot.euler_xyz_to_matrix, "euler_xyz", (3, 3)),
    (rot.matrix_to_euler_xyz, "matrix", (3,)),
    (rot.axis_angle_to_euler_xyz, "axis_angle", (3,)),
    (rot.euler_xyz_to_axis_angle, "euler_xyz", (3,)),
]
FUNCTION_IDS = [fn.__name__ for fn, _, _ in FUNCTIONS]


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_batched_leading_shape_matches_one_at_a_time(fn, kind, out_trailing):
    shape = (2, 3, 4)
    x = torch.from_numpy(_sample_inputs(np.random.default_rng(0), shape)[kind])
    out = fn(x)
    assert out.shape == (*shape, *out_trailing)
    assert out.dtype == torch.float64
    one_at_a_time = torch.stack([fn(item) for item in x.reshape(-1, *x.shape[len(shape) :])])
    _close(out.reshape(one_at_a_time.shape).numpy(), one_at_a_time.numpy(), atol=1e-12)


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_float32_torch_and_numpy_dtypes(fn, kind, out_trailing):
    x64 = _sample_inputs(np.random.default_rng(1), (5,))[kind]
    expected = fn(x64)
    assert isinstance(expected, np.ndarray) and expected.dtype == np.float64
    assert expected.shape == (5, *out_trailing)

    x32 = x64.astype(np.float32)
    out_numpy32 = fn(x32)
    assert isinstance(out_numpy32, np.ndarray) and out_numpy32.dtype == np.float32
    _close(out_numpy32, fn(x32.astype(np.float64)), atol=1e-6)

    out_torch32 = fn(torch.from_numpy(x32))
    assert out_torch32.dtype == torch.float32
    _close(out_torch32.numpy(), expected, atol=1e-4)


def _edge_inputs() -> dict[str, np.ndarray]:
    """Identity, angle pi, tiny angles and gimbal lock, in every input form."""
    aa = np.array([[0.0, 0.0, 0.0], [0.0, math.pi, 0.0], [math.pi, 0.0, 0.0], [1e-5, -2e-5, 0.0], [0.0, 0.0, -math.pi]])
    eulers = np.array([[0.3, math.pi / 2, -0.7], [-1.0, -math.pi / 2, 2.0], [0.0, 0.0, 0.0], [math.pi, 0.1, -math.pi]])
    matrices = np.concatenate([Rotation.from_rotvec(aa).as_matrix(), Rotation.from_euler("XYZ", eulers).as_matrix()])
    return {
        "axis_angle": aa,
        "quat": np.array([[1.0, 0, 0, 0], [0.0, 1, 0, 0], [-1.0, 0, 0, 0], [0.0, 0, 0, -2], [1e-4, 1, 0, 0]]),
        "matrix": matrices,
        "r6d": np.array([[1.0, 0, 0, 0, 1, 0], [2.0, 0, 0, 1, 1e-3, 0], [0.0, 0, 1, 1, 0, 0]]),
        "euler_xyz": eulers,
    }


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_numpy_and_torch_give_the_same_rotations(fn, kind, out_trailing):
    """The one implementation runs on two array libraries: they agree on random and edge inputs."""
    for x in (_sample_inputs(np.random.default_rng(2), (64,))[kind], _edge_inputs()[kind]):
        _close(fn(x), fn(torch.from_numpy(x)).numpy(), atol=1e-12)


def test_wrong_trailing_shape_is_an_input_error():
    with pytest.raises(InputError, match=r"axis_angle_to_matrix: axis-angle must have shape \[\.\.\., 3\]"):
        rot.axis_angle_to_matrix(np.zeros((2, 4)))
    with pytest.raises(InputError, match=r"\[\.\.\., 3, 3\]"):
        rot.matrix_to_quat(torch.zeros(3, 4))


# ---- gradients

GRADIENT_POINTS = {
    "identity": {
        "axis_angle": np.zeros(3),
        "r6d": np.array([1.0, 0, 0, 0, 1, 0]),
        "euler_xyz": np.zeros(3),
        "matrix": np.eye(3),
    },
    "random": {
        "axis_angle": np.array([0.3, -1.1, 0.8]),
        "r6d": np.array([0.9, 0.2, -0.3, 0.1, 1.2, 0.4]),
        "euler_xyz": np.array([0.4, -0.9, 2.5]),
        "matrix": Rotation.from_euler("XYZ", [-2.0, 1.2, 0.7]).as_matrix(),
    },
}


@pytest.mark.parametrize("point", GRADIENT_POINTS)
@pytest.mark.parametrize(
    ("fn", "kind"),
    [
        (rot.axis_angle_to_matrix, "axis_angle"),
        (rot.r6d_to_matrix, "r6d"),
        (rot.euler_xyz_to_matrix, "euler_xyz"),
        (rot.matrix_to_euler_xyz, "matrix"),
    ],
    ids=lambda value: getattr(value, "__name__", value),
)
def test_gradients_are_finite_and_correct(fn, kind, point):
    x = torch.tensor(GRADIENT_POINTS[point][kind], requires_grad=True)
    assert torch.autograd.gradcheck(fn, (x,))


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_gradients_finite_at_identity_and_angle_pi(fn, kind, out_trailing):
    at_pi = Rotation.from_rotvec([0.0, math.pi, 0.0])
    points = {
        "axis_angle": [np.zeros(3), at_pi.as_rotvec()],
        "quat": [np.array([1.0, 0, 0, 0]), at_pi.as_quat(scalar_first=True)],
        "matrix": [np.eye(3), at_pi.as_matrix()],
        "r6d": [np.array([1.0, 0, 0, 0, 1, 0]), rot.matrix_to_r6d(at_pi.as_matrix())],
        "euler_xyz": [np.zeros(3), np.array([math.pi, 0.0, 0.0])],
    }
    for value in points[kind]:
        x = torch.tensor(value, requires_grad=True)
        (grad,) = torch.autograd.grad(fn(x).sum(), x)
        assert torch.isfinite(grad).all(), (fn.__name__, value)
