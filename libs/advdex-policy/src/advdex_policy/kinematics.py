"""The canonical hand's forward kinematics and keypoint mask of advdex_common.kinematics on torch tensors: the same
computation, differentiable, in the tensor's dtype and on its device (docs/kinematics.md)."""

from __future__ import annotations

import torch

from advdex_common import jaas, kinematics
from advdex_common.kinematics import KEYPOINT_NAMES, check_shape
from advdex_common.skeleton import check_side
from advdex_policy import rotations


class TorchArrays(rotations.TorchArrays):
    """The array functions of advdex_common.kinematics.NumpyArrays, for torch tensors."""

    @staticmethod
    def constant(values, like: torch.Tensor) -> torch.Tensor:
        return torch.tensor(values, dtype=like.dtype, device=like.device)

    @staticmethod
    def permute(x: torch.Tensor, axes: tuple[int, ...]) -> torch.Tensor:
        return x.permute(axes).contiguous()


def hand_keypoints(hand: torch.Tensor, side: str = "right") -> torch.Tensor:
    """JAAS hand [..., 54] -> keypoints [..., 21, 3] (metres, KEYPOINT_NAMES order) of the given side."""
    check_side(side)
    check_shape(hand, jaas.HAND_DIM, "JAAS hand")
    keypoints = kinematics.forward_kinematics(hand.reshape(-1, jaas.HAND_DIM), side, TorchArrays)
    return keypoints.reshape(*hand.shape[:-1], len(KEYPOINT_NAMES), 3)


def jaas_keypoints(vector: torch.Tensor) -> torch.Tensor:
    """JAAS vector [..., 108] -> keypoints [..., 2, 21, 3] of [right, left]."""
    check_shape(vector, jaas.JAAS_DIM, "JAAS vector")
    return torch.stack([hand_keypoints(vector[..., jaas.hand_slice(side)], side) for side in jaas.HANDS], -3)


def keypoint_mask(mask: torch.Tensor) -> torch.Tensor:
    """JAAS mask [..., 108] -> keypoint validity [..., 2, 21] (bool), as advdex_common.kinematics.keypoint_mask."""
    check_shape(mask, jaas.JAAS_DIM, "JAAS mask")
    return kinematics.reached_keypoints(mask.bool(), TorchArrays)


def mirror_hand(hand: torch.Tensor) -> torch.Tensor:
    """A JAAS hand [..., 54] of one side -> the mirror-image hand of the other side (see
    advdex_common.kinematics.mirror_hand)."""
    check_shape(hand, jaas.HAND_DIM, "JAAS hand")
    return hand * torch.tensor(kinematics.MIRROR_HAND, dtype=hand.dtype, device=hand.device)


def mirror_points(points: torch.Tensor) -> torch.Tensor:
    """Points [..., 3] mirrored x -> -x."""
    check_shape(points, 3, "points")
    return points * torch.tensor(kinematics.MIRROR_POINT, dtype=points.dtype, device=points.device)
