"""Canonical-hand skeleton and forward kinematics, checked against independent numpy/scipy and pytorch-kinematics
computations and against poses whose keypoints are known by hand."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest
import pytorch_kinematics as pk
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_common.kinematics import (
    KEYPOINT_FINGER,
    KEYPOINT_NAMES,
    canonical_hand_description,
    canonical_hand_urdf,
    hand_keypoints,
    jaas_keypoints,
    keypoint_mask,
    mirror_hand,
    mirror_points,
)
from advdex_common.skeleton import j0, mano_template, template_keypoints

RAW = json.loads(resources.files("advdex_common").joinpath("data/mano_mean_skeleton.json").read_text())
MIRROR = np.diag([-1.0, 1.0, 1.0])
IDENTITY_R6D = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]


def raw_points(side: str) -> tuple[np.ndarray, np.ndarray]:
    """The template's 16 joints and 5 tips in metres, straight from the JSON (x negated for the left hand)."""
    joints, tips = np.array(RAW["mano16_mm"]) / 1000, np.array(RAW["tips_mm"]) / 1000
    return (joints @ MIRROR, tips @ MIRROR) if side == "left" else (joints, tips)


def flat_hand(side: str = "right") -> np.ndarray:
    hand = np.zeros(54)
    hand[0:3] = raw_points(side)[0][0]
    hand[3:9] = IDENTITY_R6D
    return hand


def random_hands(seed: int, count: int) -> np.ndarray:
    """Random hands: any wrist rotation (as a non-normalised 6D), position, Euler angles in [-pi, pi]."""
    rng = np.random.default_rng(seed)
    hands = np.empty((count, 54))
    hands[:, 0:3] = rng.normal(0, 0.3, (count, 3))
    rotation = Rotation.random(count, random_state=seed).as_matrix()
    hands[:, 3:9] = np.concatenate([rotation[:, :, 0] * 1.7, rotation[:, :, 1] * 0.6], -1)
    hands[:, 9:] = rng.uniform(-np.pi, np.pi, (count, 45))
    return hands


def gram_schmidt(d6: np.ndarray) -> np.ndarray:
    """6D -> rotation by Gram-Schmidt, in plain numpy."""
    b1 = d6[:3] / np.linalg.norm(d6[:3])
    b2 = d6[3:] - b1 * (b1 @ d6[3:])
    b2 /= np.linalg.norm(b2)
    return np.stack([b1, b2, np.cross(b1, b2)], 1)


def numpy_fk(hand: np.ndarray, side: str) -> np.ndarray:
    """Independent FK of one hand in MANO's own joint order (plain numpy + scipy), returned in keypoint order."""
    joints, tips = raw_points(side)
    names = RAW["mano16_order"]
    world_rotation = [gram_schmidt(hand[3:9])]
    world_position = [hand[0:3]]
    jaas_name = {"1": ("cmc", "mcp"), "2": ("mcp", "pip"), "3": ("ip", "dip")}
    for j in range(1, 16):
        finger, level = names[j][:-1], names[j][-1]
        joint = f"{finger}.{jaas_name[level][0 if finger == 'thumb' else 1]}"
        k = 9 + 3 * jaas.JOINTS.index(joint)
        local = Rotation.from_euler("XYZ", hand[k : k + 3]).as_matrix()
        parent = RAW["mano16_parents"][j]
        world_position.append(world_position[parent] + world_rotation[parent] @ (joints[j] - joints[parent]))
        world_rotation.append(world_rotation[parent] @ local)
    tip_positions = [
        world_position[p] + world_rotation[p] @ (tips[i] - joints[p]) for i, p in enumerate(RAW["tips_parent_mano16"])
    ]
    points = np.array(world_position + tip_positions)
    order = json.loads(RAW["keypoints21_from_mano16_plus_tips"].split(":", 1)[1])
    return points[order]


# --- skeleton ----------------------------------------------------------------------------------------------------


def test_template_matches_json_in_metres():
    template = mano_template()
    assert template.joints16.shape == (16, 3) and template.tips.shape == (5, 3)
    np.testing.assert_allclose(template.joints16, raw_points("right")[0])
    np.testing.assert_allclose(j0(), [0.09566993, 0.00638343, 0.00618631])
    np.testing.assert_allclose(j0("left"), [-0.09566993, 0.00638343, 0.00618631])
    assert template.parents16 == tuple(RAW["mano16_parents"])
    assert mano_template() is template
    with pytest.raises(ValueError):
        template.joints16[0, 0] = 1.0


def test_keypoint_names_and_fingers():
    assert KEYPOINT_NAMES[:5] == ("wrist", "thumb1", "thumb2", "thumb3", "thumb_tip")
    assert KEYPOINT_NAMES[-1] == "pinky_tip" and len(KEYPOINT_NAMES) == 21
    assert KEYPOINT_FINGER == ("wrist",) + tuple(f for f in jaas.FINGERS for _ in range(4))


def test_template_keypoints_follow_the_named_order():
    joints, tips = raw_points("right")
    everything = dict(zip(RAW["mano16_order"] + RAW["tips_order"], np.concatenate([joints, tips]), strict=True))
    expected = np.array([everything[name] for name in KEYPOINT_NAMES])
    np.testing.assert_allclose(template_keypoints("right"), expected)
    np.testing.assert_allclose(template_keypoints("left"), expected @ MIRROR)


# --- known poses -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("side", ["right", "left"])
def test_flat_hand_reproduces_the_template(side):
    np.testing.assert_allclose(hand_keypoints(flat_hand(side), side), template_keypoints(side), atol=1e-12)


def test_wrist_pose_moves_the_whole_template_rigidly():
    hand = flat_hand()
    rotation = Rotation.from_rotvec([0.3, -1.2, 0.7]).as_matrix()
    hand[0:3] = [0.1, -0.2, 0.5]
    hand[3:9] = np.concatenate([rotation[:, 0], rotation[:, 1]])
    expected = hand[0:3] + (template_keypoints() - j0()) @ rotation.T
    np.testing.assert_allclose(hand_keypoints(hand), expected, atol=1e-12)


def test_index_mcp_flexion_of_90_degrees_turns_the_finger_about_index1():
    hand = flat_hand()
    hand[9 + 3 * jaas.joint_index("index.mcp") + 2] = np.pi / 2
    points = dict(zip(KEYPOINT_NAMES, hand_keypoints(hand), strict=True))
    rest = dict(zip(KEYPOINT_NAMES, template_keypoints(), strict=True))
    pivot = rest["index1"]
    for name in ("index2", "index3", "index_tip"):
        (dx, dy, dz), moved = rest[name] - pivot, points[name] - pivot
        np.testing.assert_allclose(moved, [-dy, dx, dz], atol=1e-12)  # (x, y) turned by +90 degrees about z
        np.testing.assert_allclose(np.linalg.norm(moved), np.linalg.norm(rest[name] - pivot), atol=1e-12)
        before, after = (rest[name] - pivot)[:2], moved[:2]
        cosine = before @ after / (np.linalg.norm(before) * np.linalg.norm(after))
        np.testing.assert_allclose(cosine, 0.0, atol=1e-12)
    np.testing.assert_allclose(points["index1"], pivot, atol=1e-12)
    assert points["index_tip"][1] < pivot[1] - 0.03  # curled toward the palm (-Y)
    unchanged = [n for n in KEYPOINT_NAMES if not n.startswith("index") or n == "index1"]
    np.testing.assert_allclose([points[n] for n in unchanged], [rest[n] for n in unchanged], atol=1e-12)


# --- against independent computations ----------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), side=st.sampled_from(["right", "left"]))
def test_matches_an_independent_numpy_chain(seed, side):
    hands = random_hands(seed, 4)
    expected = np.stack([numpy_fk(hand, side) for hand in hands])
    np.testing.assert_allclose(hand_keypoints(hands, side), expected, atol=1e-12)


def evaluate_urdf(hands: np.ndarray, side: str) -> np.ndarray:
    """Keypoints from pytorch-kinematics on the canonical URDF: slot angles -> joint angles, then the wrist pose."""
    chain = pk.build_chain_from_urdf(canonical_hand_urdf(side)).to(dtype=torch.float64)
    slot = {
        f"{joint.replace('.', '_')}_{axis}": 9 + 3 * i + a
        for i, joint in enumerate(jaas.JOINTS)
        for a, axis in enumerate("xyz")
    }
    angles = torch.from_numpy(hands[:, [slot[name] for name in chain.get_joint_parameter_names()]])
    frames = chain.forward_kinematics(angles)
    local = np.stack([frames[name].get_matrix()[:, :3, 3].numpy() for name in KEYPOINT_NAMES], 1)
    rotation = np.stack([gram_schmidt(hand[3:9]) for hand in hands])
    return hands[:, None, 0:3] + np.einsum("nij,nkj->nki", rotation, local)


@pytest.mark.parametrize("side", ["right", "left"])
def test_matches_pytorch_kinematics_on_the_canonical_urdf(side):
    hands = random_hands(7, 16)
    # pytorch-kinematics parses joint origins in float32: agreement to ~1e-8 m
    np.testing.assert_allclose(hand_keypoints(hands, side), evaluate_urdf(hands, side), atol=1e-6)


def test_canonical_urdf_structure():
    tree = canonical_hand_description("right")
    revolute = [j for j in tree.joints if j.type == "revolute"]
    assert [j.name for j in revolute[:3]] == ["thumb_cmc_x", "thumb_cmc_y", "thumb_cmc_z"]
    assert [j.axis for j in revolute[:3]] == [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    assert len(revolute) == 45 and tree.root == "wrist"
    assert set(KEYPOINT_NAMES) <= {link.name for link in tree.links}
    chain = pk.build_chain_from_urdf(canonical_hand_urdf("left"))
    assert len(chain.get_joint_parameter_names()) == 45
    assert abs(sum(link.mass for link in tree.links) - 0.44) < 0.05  # a typical adult hand, about 0.4 kg


# --- shapes, dtypes, gradients, mirroring ------------------------------------------------------------------------


def test_leading_shapes_and_dtypes():
    hands = random_hands(3, 6)
    flat = hand_keypoints(hands)
    assert flat.shape == (6, 21, 3) and flat.dtype == np.float64
    np.testing.assert_allclose(hand_keypoints(hands.reshape(2, 3, 54)), flat.reshape(2, 3, 21, 3), atol=1e-12)
    assert hand_keypoints(hands[0]).shape == (21, 3)
    assert hand_keypoints(hands[:0]).shape == (0, 21, 3)
    single = hand_keypoints(hands.astype(np.float32))
    assert single.dtype == np.float32


def test_jaas_keypoints_stacks_right_then_left():
    right, left = random_hands(1, 5), random_hands(2, 5)
    both = jaas_keypoints(np.concatenate([right, left], -1))
    assert both.shape == (5, 2, 21, 3)
    np.testing.assert_allclose(both[:, 0], hand_keypoints(right, "right"))
    np.testing.assert_allclose(both[:, 1], hand_keypoints(left, "left"))


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_mirrored_hand_gives_mirrored_keypoints(seed):
    hands = random_hands(seed, 4)
    mirrored = hand_keypoints(mirror_hand(hands), "left")
    np.testing.assert_allclose(mirrored, mirror_points(hand_keypoints(hands, "right")), atol=1e-12)
    np.testing.assert_allclose(mirror_hand(mirror_hand(hands)), hands)
    rotation = np.stack([gram_schmidt(h[3:9]) for h in mirror_hand(hands)])
    np.testing.assert_allclose(rotation, MIRROR @ np.stack([gram_schmidt(h[3:9]) for h in hands]) @ MIRROR, atol=1e-12)
    euler = mirror_hand(hands)[:, 9:].reshape(4, 15, 3)
    np.testing.assert_allclose(euler, hands[:, 9:].reshape(4, 15, 3) * [1, -1, -1])


def test_left_flexion_is_a_negative_z_rotation():
    hand = flat_hand("left")
    hand[9 + 3 * jaas.joint_index("index.mcp") + 2] = -np.pi / 2
    points = dict(zip(KEYPOINT_NAMES, hand_keypoints(hand, "left"), strict=True))
    rest = dict(zip(KEYPOINT_NAMES, template_keypoints("left"), strict=True))
    assert points["index_tip"][1] < rest["index1"][1] - 0.03  # toward the palm (-Y) as the right hand does


def test_bad_input_is_reported():
    with pytest.raises(InputError, match=r"\[\.\.\., 54\]"):
        hand_keypoints(np.zeros((3, 53)))
    with pytest.raises(InputError, match="side"):
        hand_keypoints(np.zeros(54), "middle")
    with pytest.raises(InputError, match=r"\[\.\.\., 108\]"):
        keypoint_mask(np.zeros(54, bool))


# --- keypoint mask -----------------------------------------------------------------------------------------------


def keypoint_valid(mask: np.ndarray, hand: str) -> set[str]:
    row = keypoint_mask(mask)[jaas.HANDS.index(hand)]
    return {name for name, valid in zip(KEYPOINT_NAMES, row, strict=True) if valid}


def test_mask_full_and_empty():
    assert keypoint_mask(np.ones(108, bool)).all()
    assert not keypoint_mask(np.zeros(108, bool)).any()
    assert keypoint_mask(np.ones((4, 3, 108), bool)).shape == (4, 3, 2, 21)


def test_mask_needs_every_wrist_slot():
    mask = jaas.mask_of("right")
    mask[jaas.index_of("right.wrist.r6d.5")] = False
    assert keypoint_valid(mask, "right") == set()


def test_mask_twist_slots_masked_keeps_dexh13_style_fingers_valid():
    mask = jaas.mask_of(
        "right.wrist", "right.index.mcp.y", "right.index.mcp.z", "right.index.pip.z", "right.index.dip.z"
    )
    assert keypoint_valid(mask, "right") == {
        "wrist",
        "thumb1",
        "index1",
        "middle1",
        "ring1",
        "pinky1",
        "index2",
        "index3",
        "index_tip",
    }
    assert keypoint_valid(mask, "left") == set()


def test_mask_gripper_style_keeps_only_what_its_slots_reach():
    mask = jaas.mask_of("left.wrist", "left.index.mcp.z", "left.thumb.mcp.z")
    valid = keypoint_valid(mask, "left")
    assert {"index1", "index2", "thumb1"} <= valid
    assert not {"index3", "index_tip", "thumb2", "thumb3", "thumb_tip"} & valid  # thumb.cmc is masked
