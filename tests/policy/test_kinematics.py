"""advdex_policy.kinematics: the canonical hand's forward kinematics and keypoint mask on tensors agree with
advdex_common.kinematics on numpy arrays, keep the tensor's dtype and have correct gradients."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from advdex_common import kinematics
from advdex_common.errors import InputError
from advdex_policy.kinematics import hand_keypoints, jaas_keypoints, keypoint_mask, mirror_hand, mirror_points


def random_hands(seed: int, count: int) -> np.ndarray:
    """Random hands: any wrist rotation (as a non-normalised 6D), position, Euler angles in [-pi, pi]."""
    rng = np.random.default_rng(seed)
    rotation = Rotation.random(count, random_state=seed).as_matrix()
    return np.concatenate(
        [
            rng.normal(0, 0.3, (count, 3)),
            rotation[:, :, 0] * 1.7,
            rotation[:, :, 1] * 0.6,
            rng.uniform(-np.pi, np.pi, (count, 45)),
        ],
        -1,
    )


@pytest.mark.parametrize("side", ["right", "left"])
def test_tensors_and_numpy_give_the_same_keypoints(side):
    hands = random_hands(3, 6)
    expected = kinematics.hand_keypoints(hands, side)
    as_torch = hand_keypoints(torch.from_numpy(hands), side)
    assert as_torch.dtype == torch.float64
    np.testing.assert_allclose(as_torch.numpy(), expected, rtol=0, atol=1e-12)
    single = hand_keypoints(torch.from_numpy(hands.reshape(2, 3, 54)).float(), side)
    assert single.dtype == torch.float32 and single.shape == (2, 3, 21, 3)
    np.testing.assert_allclose(single.numpy().reshape(6, 21, 3), expected, atol=1e-5)
    assert hand_keypoints(torch.zeros(0, 54), side).shape == (0, 21, 3)


def test_gradients_are_finite_and_correct():
    hands = torch.from_numpy(random_hands(5, 3)).requires_grad_()
    hand_keypoints(hands).square().sum().backward()
    assert torch.isfinite(hands.grad).all() and hands.grad.abs().sum() > 0
    assert torch.autograd.gradcheck(hand_keypoints, (torch.from_numpy(random_hands(6, 2)).requires_grad_(),))


def test_jaas_keypoints_and_mirroring_match_numpy():
    vector = np.concatenate([random_hands(1, 5), random_hands(2, 5)], -1)
    np.testing.assert_allclose(jaas_keypoints(torch.from_numpy(vector)).numpy(), kinematics.jaas_keypoints(vector))
    hands = random_hands(4, 3)
    np.testing.assert_array_equal(mirror_hand(torch.from_numpy(hands)).numpy(), kinematics.mirror_hand(hands))
    points = hands[:, :3]
    np.testing.assert_array_equal(mirror_points(torch.from_numpy(points)).numpy(), kinematics.mirror_points(points))


def test_mask_torch_matches_numpy():
    rng = np.random.default_rng(0)
    mask = rng.random((7, 108)) < 0.9
    as_torch = keypoint_mask(torch.from_numpy(mask))
    assert as_torch.dtype == torch.bool
    np.testing.assert_array_equal(as_torch.numpy(), kinematics.keypoint_mask(mask))


def test_bad_input_is_reported():
    with pytest.raises(InputError, match=r"\[\.\.\., 54\]"):
        hand_keypoints(torch.zeros(3, 53))
    with pytest.raises(InputError, match="side"):
        hand_keypoints(torch.zeros(54), "middle")
    with pytest.raises(InputError, match=r"\[\.\.\., 108\]"):
        keypoint_mask(torch.zeros(54, dtype=torch.bool))
