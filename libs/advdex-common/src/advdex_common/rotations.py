"""Rotation conversions, batched, on numpy arrays. Each is written once for any array library, as
``conversion.kernel(x, xp)`` over the array functions ``xp`` (NumpyArrays here; advdex_policy.rotations runs the same
kernels on torch tensors, differentiable): the two libraries give the same rotations.

Conventions (every function here, and JAAS, uses them):

- axis-angle: unit axis * angle in radians, shape ``[..., 3]``; conversions to it give angles in [0, pi].
- quaternion: **w-first** ``(w, x, y, z)``, shape ``[..., 4]``; inputs need not be unit, outputs are unit with
  the canonical sign ``w >= 0``.
- matrix: ``[..., 3, 3]``, acting on column vectors (``v' = R @ v``), same as scipy's ``as_matrix()``.
- 6D: the first two **columns** of R, column by column: ``R00 R10 R20 R01 R11 R21`` (Zhou et al. 2019),
  decoded by Gram-Schmidt, so any 6D vector with independent halves gives a proper rotation.
- Euler: **intrinsic XYZ**, ``R = Rx(a) @ Ry(b) @ Rz(c)`` for ``(a, b, c)`` in radians, the same as scipy's
  ``from_euler("XYZ", ...)`` / ``as_euler("XYZ")``: a, c in [-pi, pi], b in [-pi/2, pi/2]. At gimbal lock
  (b = +-pi/2) only a +- c is defined; the decomposition returned is finite and reproduces R.

Every function takes an array of any leading shape, computes in float64 and returns a numpy array of the input's
float dtype (float64 for non-float input).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from advdex_common.errors import InputError

# Below this squared angle (or squared sine), closed forms divide by ~0: use their Taylor series instead.
_SMALL_SQUARED = 1e-6
_BLOCK = 65536  # rotations converted at a time: the temporaries stay in cache
NORMALIZE_EPS = 1e-12  # torch's F.normalize default, so that both libraries agree


class NumpyArrays:
    """The array functions the kernels use, for numpy arrays (advdex_policy.rotations has their torch twins)."""

    cat, stack, where, ones_like = np.concatenate, np.stack, np.where, np.ones_like
    sqrt, sin, cos, atan2 = np.sqrt, np.sin, np.cos, np.arctan2

    @staticmethod
    def sum(x):
        return x.sum(-1, keepdims=True)

    @staticmethod
    def clamp_min(x, low):
        return np.maximum(x, low)

    @staticmethod
    def tiny(x) -> float:
        return float(np.finfo(x.dtype).tiny)

    @staticmethod
    def normalize(x):
        return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), NORMALIZE_EPS)

    @staticmethod
    def take(x, index, axis: int):
        return np.take_along_axis(x, index, axis)

    @staticmethod
    def cross(a, b):
        return np.cross(a, b, axis=-1)


def _unstack(x) -> tuple:
    """The entries along the last axis."""
    return tuple(x[..., k] for k in range(x.shape[-1]))


def check_shape(conversion: Callable, shape) -> None:
    """InputError unless ``shape`` ends in the trailing shape of ``conversion``'s input."""
    trailing = conversion.trailing
    if tuple(shape[len(shape) - len(trailing) :]) != trailing:
        expected = ", ".join(["..."] + [str(n) for n in trailing])
        raise InputError(f"{conversion.__name__}: {conversion.what} must have shape [{expected}], got {tuple(shape)}")


def _rotation_op(what: str, trailing: tuple[int, ...]) -> Callable:
    """Check the input's trailing shape and run ``kernel(x, NumpyArrays)`` in float64, in cache-sized blocks. The
    conversion keeps ``kernel`` (compositions call each other's) and ``what`` / ``trailing`` (its input)."""

    def decorate(kernel: Callable) -> Callable:
        @functools.wraps(kernel)
        def conversion(x):
            x = np.asarray(x)
            out_dtype = x.dtype if np.issubdtype(x.dtype, np.floating) else np.float64
            check_shape(conversion, x.shape)
            flat = x.astype(np.float64, copy=False).reshape(-1, *trailing)
            blocks = [flat[k : k + _BLOCK] for k in range(0, len(flat), _BLOCK)]
            if len(blocks) < 2:  # an empty input is one (empty) block too
                result = kernel(flat, NumpyArrays)
            else:
                result = np.concatenate([kernel(block, NumpyArrays) for block in blocks])
            result = result.reshape(*x.shape[: x.ndim - len(trailing)], *result.shape[1:])
            return result.astype(out_dtype, copy=False)

        conversion.kernel, conversion.what, conversion.trailing = kernel, what, trailing
        return conversion

    return decorate


def _safe_sqrt(x, xp):
    """sqrt with a finite gradient at 0 (the gradient is 0 there instead of inf)."""
    return xp.sqrt(xp.clamp_min(x, xp.tiny(x)))


def _matrix(rows, xp):
    """A [..., 3, 3] matrix from 3 rows of 3 [...] entries."""
    entries = xp.stack([entry for row in rows for entry in row], -1)
    return entries.reshape(*entries.shape[:-1], 3, 3)


@_rotation_op("axis-angle", (3,))
def axis_angle_to_quat(aa, xp):
    """Axis-angle ``[..., 3]`` -> unit quaternion ``[..., 4]`` (w, x, y, z); w >= 0 for angles up to pi."""
    angle_sq = xp.sum(aa * aa)
    small = angle_sq < _SMALL_SQUARED
    angle = xp.sqrt(xp.where(small, xp.ones_like(angle_sq), angle_sq))
    w = xp.where(small, 1 - angle_sq / 8 + angle_sq**2 / 384, xp.cos(angle / 2))
    sin_half_over_angle = xp.where(small, 0.5 - angle_sq / 48 + angle_sq**2 / 3840, xp.sin(angle / 2) / angle)
    return xp.cat([w, aa * sin_half_over_angle], -1)


@_rotation_op("quaternion", (4,))
def quat_to_axis_angle(q, xp):
    """Quaternion ``[..., 4]`` (w-first, any norm) -> axis-angle ``[..., 3]`` with angle in [0, pi]."""
    q = xp.normalize(q)
    q = xp.where(q[..., :1] < 0, -q, q)
    w, xyz = q[..., :1], q[..., 1:]
    sin_half_sq = xp.sum(xyz * xyz)
    small = sin_half_sq < _SMALL_SQUARED
    sin_half = xp.sqrt(xp.where(small, xp.ones_like(sin_half_sq), sin_half_sq))
    # angle / sin(angle / 2) = 2 asin(s) / s for s = sin(angle / 2), w > 0
    angle_over_sin_half = xp.where(
        small, 2 + sin_half_sq / 3 + 3 * sin_half_sq**2 / 20, 2 * xp.atan2(sin_half, w) / sin_half
    )
    return xyz * angle_over_sin_half


@_rotation_op("quaternion", (4,))
def quat_to_matrix(q, xp):
    """Quaternion ``[..., 4]`` (w-first, any nonzero norm: it is normalised) -> matrix ``[..., 3, 3]``."""
    w, x, y, z = _unstack(q)
    s = 2 / (q * q).sum(-1)
    rows = (
        (1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)),
        (s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)),
        (s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)),
    )
    return _matrix(rows, xp)


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_quat(R, xp):
    """Rotation matrix ``[..., 3, 3]`` -> unit quaternion ``[..., 4]`` (w-first, w >= 0).

    Shepperd's method: of the four ways to solve for the quaternion, each batch element uses the one that
    divides by its largest component, so it is accurate for every rotation, angle pi included."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = _unstack(R.reshape(*R.shape[:-2], 9))
    # 4 w^2, 4 x^2, 4 y^2, 4 z^2
    four_squares = xp.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    # row k is 4 q_k * q, written with the entries of R (its k-th entry is 4 q_k^2)
    candidates = xp.stack(
        [
            xp.stack([four_squares[..., 0], m21 - m12, m02 - m20, m10 - m01], -1),
            xp.stack([m21 - m12, four_squares[..., 1], m10 + m01, m02 + m20], -1),
            xp.stack([m02 - m20, m10 + m01, four_squares[..., 2], m12 + m21], -1),
            xp.stack([m10 - m01, m02 + m20, m12 + m21, four_squares[..., 3]], -1),
        ],
        -2,
    )
    # the largest of the four squares is >= 1, so its row divides by 4 |q_k| >= 2; the floor only keeps the
    # discarded rows (and their gradients) finite
    candidates = candidates / xp.clamp_min(2 * _safe_sqrt(four_squares, xp), 1)[..., None]
    best = four_squares.argmax(-1)[..., None, None]
    q = xp.normalize(xp.take(candidates, best, -2)[..., 0, :])
    return xp.where(q[..., :1] < 0, -q, q)


@_rotation_op("axis-angle", (3,))
def axis_angle_to_matrix(aa, xp):
    """Axis-angle ``[..., 3]`` -> rotation matrix ``[..., 3, 3]``."""
    return quat_to_matrix.kernel(axis_angle_to_quat.kernel(aa, xp), xp)


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_axis_angle(R, xp):
    """Rotation matrix ``[..., 3, 3]`` -> axis-angle ``[..., 3]``, angle in [0, pi] (via the quaternion, so
    accurate near pi; at exactly pi either of the two equivalent vectors)."""
    return quat_to_axis_angle.kernel(matrix_to_quat.kernel(R, xp), xp)


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_r6d(R, xp):
    """Rotation matrix ``[..., 3, 3]`` -> 6D ``[..., 6]``: columns 0 and 1, i.e. R00 R10 R20 R01 R11 R21."""
    return xp.cat([R[..., :, 0], R[..., :, 1]], -1)


@_rotation_op("6D rotation", (6,))
def r6d_to_matrix(d6, xp):
    """6D ``[..., 6]`` (two column vectors, need not be orthonormal) -> rotation matrix ``[..., 3, 3]`` by
    Gram-Schmidt: b1 = a1 / |a1|, b2 = the unit part of a2 orthogonal to b1, b3 = b1 x b2."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = xp.normalize(a1)
    b2 = xp.normalize(a2 - xp.sum(b1 * a2) * b1)
    b3 = xp.cross(b1, b2)
    return xp.stack([b1, b2, b3], -1)


@_rotation_op("Euler angles", (3,))
def euler_xyz_to_matrix(euler, xp):
    """Intrinsic XYZ Euler angles ``[..., 3]`` (a, b, c) -> ``Rx(a) @ Ry(b) @ Rz(c)``, ``[..., 3, 3]``."""
    sa, sb, sc = _unstack(xp.sin(euler))
    ca, cb, cc = _unstack(xp.cos(euler))
    rows = (
        (cb * cc, -cb * sc, sb),
        (sa * sb * cc + ca * sc, ca * cc - sa * sb * sc, -sa * cb),
        (sa * sc - ca * sb * cc, ca * sb * sc + sa * cc, ca * cb),
    )
    return _matrix(rows, xp)


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_euler_xyz(R, xp):
    """Rotation matrix ``[..., 3, 3]`` -> intrinsic XYZ Euler angles ``[..., 3]``, the decomposition that
    scipy's ``as_euler("XYZ")`` gives away from gimbal lock (a, c in [-pi, pi], b in [-pi/2, pi/2]).

    a is solved after c, from ``R @ Rz(c)^T = Rx(a) @ Ry(b)``, whose entries for a have magnitude 1 whatever
    b is; so near and at gimbal lock, where c is ill-determined, a absorbs c's error and the angles still
    reproduce R."""
    cos_b = _safe_sqrt(R[..., 0, 0] ** 2 + R[..., 0, 1] ** 2, xp)
    b = xp.atan2(R[..., 0, 2], cos_b)
    c = xp.atan2(-R[..., 0, 1], R[..., 0, 0])
    sc, cc = xp.sin(c), xp.cos(c)
    a = xp.atan2(R[..., 2, 0] * sc + R[..., 2, 1] * cc, R[..., 1, 0] * sc + R[..., 1, 1] * cc)
    return xp.stack([a, b, c], -1)


@_rotation_op("axis-angle", (3,))
def axis_angle_to_euler_xyz(aa, xp):
    """Axis-angle ``[..., 3]`` -> intrinsic XYZ Euler angles ``[..., 3]``."""
    return matrix_to_euler_xyz.kernel(axis_angle_to_matrix.kernel(aa, xp), xp)


@_rotation_op("Euler angles", (3,))
def euler_xyz_to_axis_angle(euler, xp):
    """Intrinsic XYZ Euler angles ``[..., 3]`` -> axis-angle ``[..., 3]``, angle in [0, pi]."""
    return matrix_to_axis_angle.kernel(euler_xyz_to_matrix.kernel(euler, xp), xp)
