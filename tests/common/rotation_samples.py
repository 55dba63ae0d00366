"""Rotation inputs in every form the conversions take: random batches and edge cases."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from advdex_common import rotations as rot


def sample_inputs(rng: np.random.Generator, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    return {
        "axis_angle": rng.normal(size=(*shape, 3)),
        "quat": rng.normal(size=(*shape, 4)),
        "matrix": Rotation.random(math.prod(shape), random_state=rng).as_matrix().reshape(*shape, 3, 3),
        "r6d": rng.normal(size=(*shape, 6)),
        "euler_xyz": rng.uniform(-math.pi, math.pi, size=(*shape, 3)) * [1, 0.5, 1],
    }


def edge_inputs() -> dict[str, np.ndarray]:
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


# (conversion, input form, trailing output shape)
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
