"""The rotation conversions of advdex_common.rotations on torch tensors: the same kernels (so the same rotations
and conventions) run with torch's array functions, differentiable, in the tensor's dtype and on its device."""

from __future__ import annotations

import functools
from collections.abc import Callable

import torch
import torch.nn.functional as F

from advdex_common import rotations


class TorchArrays:
    """The array functions of advdex_common.rotations.NumpyArrays, for torch tensors (differentiable)."""

    cat, stack, where, ones_like = torch.cat, torch.stack, torch.where, torch.ones_like
    sqrt, sin, cos, atan2 = torch.sqrt, torch.sin, torch.cos, torch.atan2

    @staticmethod
    def sum(x):
        return x.sum(-1, keepdim=True)

    @staticmethod
    def clamp_min(x, low):
        return x.clamp_min(low)

    @staticmethod
    def tiny(x) -> float:
        return torch.finfo(x.dtype).tiny

    @staticmethod
    def normalize(x):
        return F.normalize(x, dim=-1, eps=rotations.NORMALIZE_EPS)

    @staticmethod
    def take(x, index, axis: int):
        return torch.take_along_dim(x, index, axis)

    @staticmethod
    def cross(a, b):
        return torch.linalg.cross(a, b, dim=-1)


def _on_tensors(conversion: Callable) -> Callable:
    """``conversion`` of advdex_common.rotations for a tensor of any leading shape and float dtype."""

    @functools.wraps(conversion)
    def on_tensor(x: torch.Tensor) -> torch.Tensor:
        rotations.check_shape(conversion, x.shape)
        return conversion.kernel(x, TorchArrays)

    return on_tensor


axis_angle_to_quat = _on_tensors(rotations.axis_angle_to_quat)
quat_to_axis_angle = _on_tensors(rotations.quat_to_axis_angle)
quat_to_matrix = _on_tensors(rotations.quat_to_matrix)
matrix_to_quat = _on_tensors(rotations.matrix_to_quat)
axis_angle_to_matrix = _on_tensors(rotations.axis_angle_to_matrix)
matrix_to_axis_angle = _on_tensors(rotations.matrix_to_axis_angle)
matrix_to_r6d = _on_tensors(rotations.matrix_to_r6d)
r6d_to_matrix = _on_tensors(rotations.r6d_to_matrix)
euler_xyz_to_matrix = _on_tensors(rotations.euler_xyz_to_matrix)
matrix_to_euler_xyz = _on_tensors(rotations.matrix_to_euler_xyz)
axis_angle_to_euler_xyz = _on_tensors(rotations.axis_angle_to_euler_xyz)
euler_xyz_to_axis_angle = _on_tensors(rotations.euler_xyz_to_axis_angle)
