"""Rotation conversions: batched, differentiable torch with numpy in / numpy out.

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

Every function takes a torch tensor of any leading shape and float dtype (the result keeps its dtype and
device and is differentiable), or a numpy array, which is computed in float64 and returned as a numpy array of
the input's float dtype (float64 for non-float input).
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F

from advdex_common.errors import InputError

# Below this squared angle (or squared sine), closed forms divide by ~0: use their Taylor series instead.
_SMALL_SQUARED = 1e-6
_NUMPY_BLOCK = 65536


_thread_lock = threading.Lock()
_single_threaded = {"users": 0, "threads": 1}


@contextlib.contextmanager
def _one_thread():
    """Run torch on one intra-op thread while any caller is inside (safe when callers run in threads)."""
    with _thread_lock:
        if _single_threaded["users"] == 0:
            _single_threaded["threads"] = torch.get_num_threads()
            torch.set_num_threads(1)
        _single_threaded["users"] += 1
    try:
        yield
    finally:
        with _thread_lock:
            _single_threaded["users"] -= 1
            if _single_threaded["users"] == 0:
                torch.set_num_threads(_single_threaded["threads"])


def _rotation_op(name: str, trailing: tuple[int, ...]) -> Callable:
    """Check the input's trailing shape and let a torch function take numpy in and give numpy out."""

    def decorate(fn: Callable[[torch.Tensor], torch.Tensor]) -> Callable:
        @functools.wraps(fn)
        def wrapper(x):
            is_numpy = not isinstance(x, torch.Tensor)
            if is_numpy:
                x = np.asarray(x)
                out_dtype = x.dtype if np.issubdtype(x.dtype, np.floating) else np.float64
                x = torch.from_numpy(x.astype(np.float64, copy=False))
            if tuple(x.shape[len(x.shape) - len(trailing) :]) != trailing:
                expected = ", ".join(["..."] + [str(n) for n in trailing])
                raise InputError(f"{fn.__name__}: {name} must have shape [{expected}], got {tuple(x.shape)}")
            if not is_numpy:
                return fn(x)
            # numpy batches go through in cache-sized blocks on one thread: several times faster than one huge
            # batch, and than torch's thread pool on such small elementwise ops when the cores are busy
            flat = x.reshape(-1, *trailing)
            with _one_thread():
                result = torch.cat([fn(block) for block in flat.split(_NUMPY_BLOCK)]) if len(flat) else fn(flat)
            result = result.reshape(*x.shape[: x.ndim - len(trailing)], *result.shape[1:])
            return result.numpy().astype(out_dtype, copy=False)

        return wrapper

    return decorate


def _safe_sqrt(x: torch.Tensor) -> torch.Tensor:
    """sqrt with a finite gradient at 0 (the gradient is 0 there instead of inf)."""
    return torch.sqrt(x.clamp_min(torch.finfo(x.dtype).tiny))


@_rotation_op("axis-angle", (3,))
def axis_angle_to_quat(aa: torch.Tensor) -> torch.Tensor:
    """Axis-angle ``[..., 3]`` -> unit quaternion ``[..., 4]`` (w, x, y, z); w >= 0 for angles up to pi."""
    angle_sq = (aa * aa).sum(-1, keepdim=True)
    small = angle_sq < _SMALL_SQUARED
    angle = torch.sqrt(torch.where(small, torch.ones_like(angle_sq), angle_sq))
    w = torch.where(small, 1 - angle_sq / 8 + angle_sq**2 / 384, torch.cos(angle / 2))
    sin_half_over_angle = torch.where(small, 0.5 - angle_sq / 48 + angle_sq**2 / 3840, torch.sin(angle / 2) / angle)
    return torch.cat([w, aa * sin_half_over_angle], -1)


@_rotation_op("quaternion", (4,))
def quat_to_axis_angle(q: torch.Tensor) -> torch.Tensor:
    """Quaternion ``[..., 4]`` (w-first, any norm) -> axis-angle ``[..., 3]`` with angle in [0, pi]."""
    q = F.normalize(q, dim=-1)
    q = torch.where(q[..., :1] < 0, -q, q)
    w, xyz = q[..., :1], q[..., 1:]
    sin_half_sq = (xyz * xyz).sum(-1, keepdim=True)
    small = sin_half_sq < _SMALL_SQUARED
    sin_half = torch.sqrt(torch.where(small, torch.ones_like(sin_half_sq), sin_half_sq))
    # angle / sin(angle / 2) = 2 asin(s) / s for s = sin(angle / 2), w > 0
    angle_over_sin_half = torch.where(
        small, 2 + sin_half_sq / 3 + 3 * sin_half_sq**2 / 20, 2 * torch.atan2(sin_half, w) / sin_half
    )
    return xyz * angle_over_sin_half


@_rotation_op("quaternion", (4,))
def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Quaternion ``[..., 4]`` (w-first, any nonzero norm: it is normalised) -> matrix ``[..., 3, 3]``."""
    w, x, y, z = q.unbind(-1)
    s = 2 / (q * q).sum(-1)
    rows = (
        (1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)),
        (s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)),
        (s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)),
    )
    return torch.stack([entry for row in rows for entry in row], -1).unflatten(-1, (3, 3))


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_quat(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrix ``[..., 3, 3]`` -> unit quaternion ``[..., 4]`` (w-first, w >= 0).

    Shepperd's method: of the four ways to solve for the quaternion, each batch element uses the one that
    divides by its largest component, so it is accurate for every rotation, angle pi included."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = R.flatten(-2).unbind(-1)
    # 4 w^2, 4 x^2, 4 y^2, 4 z^2
    four_squares = torch.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    # row k is 4 q_k * q, written with the entries of R (its k-th entry is 4 q_k^2)
    candidates = torch.stack(
        [
            torch.stack([four_squares[..., 0], m21 - m12, m02 - m20, m10 - m01], -1),
            torch.stack([m21 - m12, four_squares[..., 1], m10 + m01, m02 + m20], -1),
            torch.stack([m02 - m20, m10 + m01, four_squares[..., 2], m12 + m21], -1),
            torch.stack([m10 - m01, m02 + m20, m12 + m21, four_squares[..., 3]], -1),
        ],
        -2,
    )
    # the largest of the four squares is >= 1, so its row divides by 4 |q_k| >= 2; the floor only keeps the
    # discarded rows (and their gradients) finite
    candidates = candidates / (2 * _safe_sqrt(four_squares)).clamp_min(1)[..., None]
    best = four_squares.argmax(-1)[..., None, None].expand(*R.shape[:-2], 1, 4)
    q = F.normalize(candidates.gather(-2, best).squeeze(-2), dim=-1)
    return torch.where(q[..., :1] < 0, -q, q)


@_rotation_op("axis-angle", (3,))
def axis_angle_to_matrix(aa: torch.Tensor) -> torch.Tensor:
    """Axis-angle ``[..., 3]`` -> rotation matrix ``[..., 3, 3]``."""
    return quat_to_matrix(axis_angle_to_quat(aa))


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_axis_angle(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrix ``[..., 3, 3]`` -> axis-angle ``[..., 3]``, angle in [0, pi] (via the quaternion, so
    accurate near pi; at exactly pi either of the two equivalent vectors)."""
    return quat_to_axis_angle(matrix_to_quat(R))


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_r6d(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrix ``[..., 3, 3]`` -> 6D ``[..., 6]``: columns 0 and 1, i.e. R00 R10 R20 R01 R11 R21."""
    return torch.cat([R[..., :, 0], R[..., :, 1]], -1)


@_rotation_op("6D rotation", (6,))
def r6d_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """6D ``[..., 6]`` (two column vectors, need not be orthonormal) -> rotation matrix ``[..., 3, 3]`` by
    Gram-Schmidt: b1 = a1 / |a1|, b2 = the unit part of a2 orthogonal to b1, b3 = b1 x b2."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = F.normalize(a1, dim=-1)
    b2 = F.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], -1)


@_rotation_op("Euler angles", (3,))
def euler_xyz_to_matrix(euler: torch.Tensor) -> torch.Tensor:
    """Intrinsic XYZ Euler angles ``[..., 3]`` (a, b, c) -> ``Rx(a) @ Ry(b) @ Rz(c)``, ``[..., 3, 3]``."""
    sa, sb, sc = torch.sin(euler).unbind(-1)
    ca, cb, cc = torch.cos(euler).unbind(-1)
    rows = (
        (cb * cc, -cb * sc, sb),
        (sa * sb * cc + ca * sc, ca * cc - sa * sb * sc, -sa * cb),
        (sa * sc - ca * sb * cc, ca * sb * sc + sa * cc, ca * cb),
    )
    return torch.stack([entry for row in rows for entry in row], -1).unflatten(-1, (3, 3))


@_rotation_op("rotation matrix", (3, 3))
def matrix_to_euler_xyz(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrix ``[..., 3, 3]`` -> intrinsic XYZ Euler angles ``[..., 3]``, the decomposition that
    scipy's ``as_euler("XYZ")`` gives away from gimbal lock (a, c in [-pi, pi], b in [-pi/2, pi/2]).

    a is solved after c, from ``R @ Rz(c)^T = Rx(a) @ Ry(b)``, whose entries for a have magnitude 1 whatever
    b is; so near and at gimbal lock, where c is ill-determined, a absorbs c's error and the angles still
    reproduce R."""
    cos_b = _safe_sqrt(R[..., 0, 0] ** 2 + R[..., 0, 1] ** 2)
    b = torch.atan2(R[..., 0, 2], cos_b)
    c = torch.atan2(-R[..., 0, 1], R[..., 0, 0])
    sc, cc = torch.sin(c), torch.cos(c)
    a = torch.atan2(R[..., 2, 0] * sc + R[..., 2, 1] * cc, R[..., 1, 0] * sc + R[..., 1, 1] * cc)
    return torch.stack([a, b, c], -1)


@_rotation_op("axis-angle", (3,))
def axis_angle_to_euler_xyz(aa: torch.Tensor) -> torch.Tensor:
    """Axis-angle ``[..., 3]`` -> intrinsic XYZ Euler angles ``[..., 3]``."""
    return matrix_to_euler_xyz(axis_angle_to_matrix(aa))


@_rotation_op("Euler angles", (3,))
def euler_xyz_to_axis_angle(euler: torch.Tensor) -> torch.Tensor:
    """Intrinsic XYZ Euler angles ``[..., 3]`` -> axis-angle ``[..., 3]``, angle in [0, pi]."""
    return matrix_to_axis_angle(euler_xyz_to_matrix(euler))
