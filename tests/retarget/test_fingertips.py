"""The fingertip mapping of the DexH13 (advdex_retarget): the round trip DexH13 -> JAAS -> DexH13 keeps the
fingertips, a canonical pose's fingertips are where the DexH13 puts its own, an unreachable pose gives a finite
nearest pose and is counted, and the default and slot maps are chosen as documented (docs/embodiments.md,
"One meaning of JAAS")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments import get_embodiment
from advdex_common.embodiments.base import wrist_to_jaas
from advdex_common.errors import InputError
from advdex_common.kinematics import KEYPOINT_NAMES, hand_keypoints, mirror_hand
from advdex_retarget import REACH_TOLERANCE, UNREACHABLE, mapped_embodiment, mapping_for

HAND = mapped_embodiment("dexh13", "fingertips")
SLOTS = get_embodiment("dexh13")
ROUND_TRIP_TOLERANCE = REACH_TOLERANCE  # 5 mm, every fingertip (docs/embodiments.md, "One meaning of JAAS")
TIPS = [KEYPOINT_NAMES.index(f"{f}_tip") for f in ("thumb", "index", "middle", "ring")]


def robot_tips(native: np.ndarray) -> np.ndarray:
    """(N, 19) DexH13 native hands -> (N, 4, 3) world positions of thumb, index, middle and ring tips."""
    out = []
    for row in np.atleast_2d(native):
        points = HAND.robot.points(row[6:])
        out.append(points @ Rotation.from_rotvec(row[3:6]).as_matrix().T + row[0:3])
    return np.stack(out)


def native_hands(fractions: list[float], wrist: list[float]) -> np.ndarray:
    q = SLOTS.lower + np.asarray(fractions).reshape(-1, 13) * (SLOTS.upper - SLOTS.lower)
    return np.concatenate([np.broadcast_to(wrist, (len(q), 6)), q], axis=1)


@settings(max_examples=15, deadline=None)
@given(
    st.lists(st.floats(0.0, 1.0), min_size=13, max_size=13),
    st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6),
)
def test_the_round_trip_dexh13_jaas_dexh13_keeps_every_fingertip_within_the_reach_tolerance(fractions, wrist):
    native = native_hands(fractions, wrist)
    hand = HAND.hand_to_jaas(native, "right")
    back, report = HAND.hand_from_jaas(hand, "right")
    distances = np.linalg.norm(robot_tips(back) - robot_tips(native), axis=-1)
    assert distances.max() < ROUND_TRIP_TOLERANCE
    assert np.isfinite(back).all()


def test_a_trajectory_round_trips_frame_after_frame_and_the_left_hand_as_the_right():
    rng = np.random.default_rng(0)
    steps = np.cumsum(rng.normal(0.0, 0.05, (40, 13)), axis=0)
    q = np.clip(0.5 * (SLOTS.lower + SLOTS.upper) + steps, SLOTS.lower, SLOTS.upper)
    native = np.concatenate([np.zeros((40, 6)), q], axis=1)
    right = HAND.hand_to_jaas(native, "right")
    back, _ = HAND.hand_from_jaas(right, "right")
    assert np.linalg.norm(robot_tips(back) - robot_tips(native), axis=-1).max() < ROUND_TRIP_TOLERANCE
    left = HAND.hand_to_jaas(native, "left")
    np.testing.assert_allclose(left[:, jaas.FINGER_JOINTS], mirror_hand(right)[:, jaas.FINGER_JOINTS], atol=1e-9)
    np.testing.assert_allclose(HAND.hand_from_jaas(left, "left")[0][:, 6:], back[:, 6:], atol=1e-9)


def canonical_grip() -> np.ndarray:
    """A canonical hand closing on something in front of the palm: fingers flexed, the thumb across."""
    hand = np.zeros(jaas.HAND_DIM)
    hand[jaas.WRIST] = wrist_to_jaas(np.eye(3), np.zeros(3))
    for finger in ("index", "middle", "ring"):
        for joint, angle in (("mcp", 0.4), ("pip", 0.6), ("dip", 0.4)):
            hand[jaas.HAND_SLOT_NAMES.index(f"{finger}.{joint}.z")] = angle
    for slot, angle in (("thumb.cmc.z", 0.3), ("thumb.mcp.y", -0.6), ("thumb.ip.y", -0.5)):
        hand[jaas.HAND_SLOT_NAMES.index(slot)] = angle
    return hand


def mapped_targets(hand: np.ndarray) -> np.ndarray:
    """Where docs/embodiments.md puts a canonical hand's fingertips on the DexH13 (its palm frame): each finger's
    first joint plus the ratio of the rest lengths (first joint to tip) times the canonical tip from its first
    joint, with the wrist frame of dexh13.yaml between the hands."""
    rotation, xyz = SLOTS.wrist_in_canonical["right"]
    rest = np.zeros(jaas.HAND_DIM)
    rest[jaas.WRIST] = hand[jaas.WRIST]
    points, flat = hand_keypoints(hand), hand_keypoints(rest)
    first_joints = HAND.robot_base  # the links of index_0 ... thumb_0, at their origins whatever the angles
    robot_rest = HAND.robot.points(np.zeros(13))
    out = []
    for k, finger in enumerate(("thumb", "index", "middle", "ring")):
        base = KEYPOINT_NAMES.index(f"{finger}1")
        scale = np.linalg.norm(robot_rest[k] - first_joints[k]) / np.linalg.norm(flat[TIPS[k]] - flat[base])
        offset = (points[TIPS[k]] - points[base]) @ rotation  # canonical -> palm frame axes
        out.append(first_joints[k] + scale * offset)
    return np.stack(out)


def test_the_dexh13_puts_its_fingertips_where_a_grip_s_canonical_fingertips_map():
    hand = canonical_grip()
    native, report = HAND.hand_from_jaas(hand[None], "right")
    np.testing.assert_allclose(native[0, :6], SLOTS.hand_from_jaas(hand[None], "right")[0][0, :6], atol=1e-9)
    reached = HAND.robot.points(native[0, 6:])
    assert np.linalg.norm(reached - mapped_targets(hand), axis=-1).max() < REACH_TOLERANCE
    assert report.summary() == {}
    # the slot map misses them by centimetres: the fingers differ in size
    by_slots, _ = SLOTS.hand_from_jaas(hand[None], "right")
    assert np.linalg.norm(HAND.robot.points(by_slots[0, 6:]) - mapped_targets(hand), axis=-1).max() > 0.01


def test_an_unreachable_pose_gives_a_finite_nearest_pose_within_the_limits_and_is_counted():
    hand = np.tile(canonical_grip(), (3, 1))
    hand[1, jaas.HAND_SLOT_NAMES.index("index.mcp.z")] = -2.5  # bent far backwards: out of the DexH13's reach
    hand[2, jaas.HAND_SLOT_NAMES.index("thumb.cmc.y")] = 3.0
    native, report = HAND.hand_from_jaas(hand, "right")
    assert np.isfinite(native).all()
    assert (native[:, 6:] >= SLOTS.lower).all() and (native[:, 6:] <= SLOTS.upper).all()
    assert report.summary()[UNREACHABLE]["frames"] == 2
    assert report.summary()[UNREACHABLE]["max_excess"] > REACH_TOLERANCE
    # the nearest pose: the reachable frame is unchanged by the others
    alone, _ = HAND.hand_from_jaas(hand[:1], "right")
    np.testing.assert_allclose(native[0], alone[0], atol=1e-6)


def test_each_embodiment_has_its_documented_default_and_the_slot_map_on_request():
    assert mapping_for("dexh13") == mapping_for("mano") == mapping_for("gripper") == "slots"
    assert mapping_for("dexh13", "fingertips") == "fingertips"
    assert mapped_embodiment("dexh13", "slots") is SLOTS
    with pytest.raises(InputError, match="fingertip"):
        mapping_for("gripper", "fingertips")
    with pytest.raises(InputError, match="unknown"):
        mapping_for("dexh13", "tips")


def test_the_mask_holds_the_wrist_and_every_slot_of_the_four_fingers():
    mask = HAND.hand_mask("right")
    names = [n for n, m in zip(jaas.HAND_SLOT_NAMES, mask, strict=True) if m]
    assert len(names) == 9 + 36 and not any(n.startswith("pinky") for n in names)
