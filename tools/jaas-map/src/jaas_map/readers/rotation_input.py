"""Rotations as pose estimators write them: axis-angle vectors or 3x3 rotation matrices, told apart by shape.

HaMeR, HaWoR and VITRA give MANO rotations as matrices (``global_orient`` (T, 3, 3) or (T, 1, 3, 3),
``hand_pose`` (T, 15, 3, 3)); fitting code usually gives axis-angle (``(T, 3)``, ``(T, 45)`` or ``(T, 15, 3)``).
Both come out as axis-angle ``(T, 3 * joints)``, the MANO native layout.
"""

from __future__ import annotations

import numpy as np

from advdex_common.errors import InputError
from advdex_common.rotations import matrix_to_axis_angle
from jaas_map.readers.npz import check_array

# |R^T R - I| and |det R - 1| allowed: float32 matrices out of a network (Rodrigues, Gram-Schmidt or SVD) are
# orthonormal to about 1e-6; anything off by more than 1e-3 is not a rotation (a scaled, skewed or transposed-
# and-scaled array), and converting it would silently pick some nearby rotation.
ORTHONORMAL_TOLERANCE = 1e-3


def is_matrix_form(value: np.ndarray, joints: int) -> bool:
    """Whether ``value`` holds ``joints`` 3x3 matrices per frame: (T, joints, 3, 3), or (T, 3, 3) for one joint."""
    return value.shape[1:] == (joints, 3, 3) or (joints == 1 and value.ndim == 3 and value.shape[1:] == (3, 3))


def rotations_as_axis_angle(path: str, key: str, value: np.ndarray, joints: int, frames: int | None) -> np.ndarray:
    """(T, 3 * joints) float64 axis-angle of ``joints`` rotations per frame, given as axis-angle or matrices.

    Matrices are checked to be rotations (orthonormal, det +1; one-line error naming key, frame and joint).
    Axis-angle input is checked as before: finite, and |value| <= 2 pi (radians, not degrees)."""
    if value.ndim >= 3 and is_matrix_form(value, joints):
        matrices = check_array(path, key, value.reshape(len(value), joints, 3, 3), (joints, 3, 3), frames)
        check_rotation_matrices(path, key, matrices)
        return matrix_to_axis_angle(matrices).reshape(len(matrices), 3 * joints)
    if value.ndim == 3 and value.shape[1:] == (joints, 3):
        value = value.reshape(len(value), 3 * joints)
    return check_array(path, key, value, (3 * joints,), frames, angles=True)


def check_rotation_matrices(path: str, key: str, matrices: np.ndarray) -> None:
    """Refuse (T, J, 3, 3) matrices that are not proper rotations, naming the first bad frame and joint."""
    gram = np.einsum("...ji,...jk->...ik", matrices, matrices) - np.eye(3)
    off = np.abs(gram).max(axis=(-2, -1))
    det = np.linalg.det(matrices)
    bad = (off > ORTHONORMAL_TOLERANCE) | (np.abs(det - 1) > ORTHONORMAL_TOLERANCE)
    if bad.any():
        frame, joint = (int(i) for i in np.argwhere(bad)[0])
        where = f"frame {frame}" + (f", joint {joint}" if matrices.shape[1] > 1 else "")
        raise InputError(
            f"{path}: {key!r} at {where} is not a rotation matrix (|R^T R - I| = {off[frame, joint]:.2g}, "
            f"det {det[frame, joint]:.3f}); expected orthonormal 3x3 matrices with det +1"
        )
