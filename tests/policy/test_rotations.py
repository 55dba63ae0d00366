"""advdex_policy.rotations: the kernels of advdex_common.rotations on tensors give the same rotations as on numpy
arrays, keep the tensor's shape and dtype, and have finite, correct gradients."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation
from tests.common.rotation_samples import FUNCTION_IDS, FUNCTIONS, edge_inputs, sample_inputs

from advdex_common import rotations as rot
from advdex_common.errors import InputError
from advdex_policy import rotations as torch_rot


def _on_tensors(fn):
    return getattr(torch_rot, fn.__name__)


def _close(actual, expected, atol: float) -> None:
    np.testing.assert_allclose(actual, expected, rtol=0, atol=atol)


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_batched_leading_shape_matches_one_at_a_time(fn, kind, out_trailing):
    shape = (2, 3, 4)
    x = torch.from_numpy(sample_inputs(np.random.default_rng(0), shape)[kind])
    out = _on_tensors(fn)(x)
    assert out.shape == (*shape, *out_trailing)
    assert out.dtype == torch.float64
    one_at_a_time = torch.stack([_on_tensors(fn)(item) for item in x.reshape(-1, *x.shape[len(shape) :])])
    _close(out.reshape(one_at_a_time.shape).numpy(), one_at_a_time.numpy(), atol=1e-12)


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_float32_tensors_stay_float32(fn, kind, out_trailing):
    x64 = sample_inputs(np.random.default_rng(1), (5,))[kind]
    out_torch32 = _on_tensors(fn)(torch.from_numpy(x64.astype(np.float32)))
    assert out_torch32.dtype == torch.float32
    _close(out_torch32.numpy(), fn(x64), atol=1e-4)


@pytest.mark.parametrize(("fn", "kind", "out_trailing"), FUNCTIONS, ids=FUNCTION_IDS)
def test_numpy_and_torch_give_the_same_rotations(fn, kind, out_trailing):
    """The one implementation runs on two array libraries: they agree on random and edge inputs."""
    for x in (sample_inputs(np.random.default_rng(2), (64,))[kind], edge_inputs()[kind]):
        _close(fn(x), _on_tensors(fn)(torch.from_numpy(x)).numpy(), atol=1e-12)


def test_wrong_trailing_shape_is_an_input_error():
    with pytest.raises(InputError, match=r"matrix_to_quat: rotation matrix must have shape \[\.\.\., 3, 3\]"):
        torch_rot.matrix_to_quat(torch.zeros(3, 4))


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
        (torch_rot.axis_angle_to_matrix, "axis_angle"),
        (torch_rot.r6d_to_matrix, "r6d"),
        (torch_rot.euler_xyz_to_matrix, "euler_xyz"),
        (torch_rot.matrix_to_euler_xyz, "matrix"),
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
        (grad,) = torch.autograd.grad(_on_tensors(fn)(x).sum(), x)
        assert torch.isfinite(grad).all(), (fn.__name__, value)
