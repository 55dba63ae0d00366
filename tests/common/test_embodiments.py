"""Embodiment mappings: round trips within joint limits, shared slots across embodiments, mapping-file errors."""

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments import get_embodiment, load_mapping, shipped_mapping
from advdex_common.errors import InputError
from advdex_common.kinematics import KEYPOINT_NAMES, hand_keypoints

finite = st.floats(-1.0, 1.0, allow_nan=False)


def axis_angles(n):
    """n axis-angle vectors with angle < pi, where the representation is unique."""
    return arrays(np.float64, (n, 3), elements=st.floats(-1.8, 1.8, allow_nan=False))


def assert_same_native(back, native, width):
    """Equal native pairs, comparing wrist axis-angles as rotations (float32 JAAS is ill-conditioned near pi)."""
    back, native = back.reshape(len(back), 2, width), native.reshape(len(native), 2, width)
    np.testing.assert_allclose(
        Rotation.from_rotvec(back[..., 3:6].reshape(-1, 3)).as_matrix(),
        Rotation.from_rotvec(native[..., 3:6].reshape(-1, 3)).as_matrix(),
        atol=2e-6,
    )
    np.testing.assert_allclose(back[..., :3], native[..., :3], atol=2e-6)
    np.testing.assert_allclose(back[..., 6:], native[..., 6:], atol=2e-5)


def pair(native, hands):
    d = native.shape[-1]
    out = np.zeros((len(native), 2 * d))
    for k, side in enumerate(jaas.HANDS):
        if side in hands:
            out[:, k * d : (k + 1) * d] = native
    return out


hand_sets = st.sampled_from([("right",), ("left",), ("right", "left")])


@settings(max_examples=40, deadline=None)
@given(
    transl=arrays(np.float64, (4, 3), elements=finite),
    orient=axis_angles(4),
    pose=arrays(np.float64, (4, 45), elements=st.floats(-1.0, 1.0)),
    hands=hand_sets,
)
def test_mano_round_trip(transl, orient, pose, hands):
    mano = get_embodiment("mano")
    native = pair(np.concatenate([transl, orient, pose], axis=1), hands)
    vector, mask = mano.to_jaas(native, hands)
    back, report = mano.from_jaas(vector, mask)
    assert_same_native(back, native, 51)
    assert report.total == 0
    assert mask.sum() == 54 * len(hands)


def test_mano_wrist_is_transl_plus_j0():
    mano = get_embodiment("mano")
    native = np.zeros((1, 102))
    native[0, :3] = [0.1, 0.2, 0.3]
    native[0, 3:6] = [0.5, -0.2, 0.1]  # the wrist joint stays put under global rotation: it is the pivot
    vector, _ = mano.to_jaas(native, ("right",))
    np.testing.assert_allclose(vector[0, :3], [0.1 + 0.09566993, 0.2 + 0.00638343, 0.3 + 0.00618631], atol=1e-6)


def test_mano_euler_slots_match_scipy():
    mano = get_embodiment("mano")
    rng = np.random.default_rng(1)
    native = np.zeros((1, 102))
    native[0, 6:51] = rng.uniform(-0.8, 0.8, 45)
    vector, _ = mano.to_jaas(native, ("right",))
    # MANO joint 0 is index1 -> JAAS index.mcp
    expected = Rotation.from_rotvec(native[0, 6:9]).as_euler("XYZ")
    np.testing.assert_allclose(vector[0, jaas.slice_of("right.index.mcp")], expected, atol=1e-6)
    expected_thumb = Rotation.from_rotvec(native[0, 6 + 36 : 6 + 39]).as_euler("XYZ")  # thumb1 -> thumb.cmc
    np.testing.assert_allclose(vector[0, jaas.slice_of("right.thumb.cmc")], expected_thumb, atol=1e-6)


@pytest.mark.parametrize("name", ["dexh13", "gripper"])
@settings(max_examples=30, deadline=None, phases=[Phase.generate])
@given(data=st.data(), hands=hand_sets)
def test_robot_round_trip_within_limits(name, data, hands):
    hand = get_embodiment(name)
    q = np.column_stack(
        [
            data.draw(arrays(np.float64, 3, elements=st.floats(lo, hi)))
            for lo, hi in zip(hand.lower, hand.upper, strict=True)
        ]
    )
    wrist = np.concatenate([data.draw(arrays(np.float64, (3, 3), elements=finite)), data.draw(axis_angles(3))], 1)
    native = pair(np.concatenate([wrist, q], axis=1), hands)
    vector, mask = hand.to_jaas(native, hands)
    back, report = hand.from_jaas(vector, mask)
    assert_same_native(back, native, hand.native_dim)
    assert report.total == 0


def test_dexh13_masks_pinky_and_twist():
    hand = get_embodiment("dexh13")
    mask = hand.hand_mask("right")
    names = np.array(jaas.HAND_SLOT_NAMES)
    assert not mask[[n.startswith("pinky") for n in names]].any()
    assert not mask[[n.endswith(".x") and not n.startswith("wrist") for n in names]].any()
    assert mask[jaas.WRIST].all()
    assert mask.sum() == 9 + 13 + 3


def test_clipping_is_reported():
    hand = get_embodiment("dexh13")
    vector = np.zeros((2, 108))
    vector[:, 3:9] = [1, 0, 0, 0, 1, 0]
    vector[0, jaas.index_of("right.index.mcp.z")] = 2.0  # beyond index_1's 1.57
    native, report = hand.from_jaas(vector, hand.to_jaas(np.zeros((1, 38)), ("right",))[1])
    assert native[0, 6 + 1] == pytest.approx(1.57)
    assert report.summary() == {"index_1": {"frames": 1, "max_excess": pytest.approx(0.43)}}


def test_gripper_width_map_is_monotone_and_invertible():
    hand = get_embodiment("gripper")
    widths = np.linspace(0, 0.08, 9)
    native = np.zeros((9, 14))
    native[:, 3:6] = 0.0
    native[:, 6] = widths
    vector, mask = hand.to_jaas(native, ("right",))
    index = vector[:, jaas.index_of("right.index.mcp.z")]
    thumb = vector[:, jaas.index_of("right.thumb.mcp.z")]
    assert np.all(np.diff(index) < 0) and np.all(np.diff(thumb) < 0)  # wider jaw = less flexion
    assert index[0] == pytest.approx(1.2) and index[-1] == pytest.approx(0.0, abs=1e-6)
    back, _ = hand.from_jaas(vector, mask)
    np.testing.assert_allclose(back[:, 6], widths, atol=1e-6)


def test_dexh13_fist_closes_the_shared_mano_fingers():
    dexh13, mano = get_embodiment("dexh13"), get_embodiment("mano")
    fist = np.zeros((1, 38))
    fist[0, 6:19] = [0, 1.4, 1.2, 0, 1.4, 1.2, 0, 1.4, 1.2, 0.2, 0.5, 0.6, 0.6]
    vector, mask = dexh13.to_jaas(fist, ("right",))
    as_mano, _ = mano.from_jaas(vector, mask)
    flat = np.zeros((1, 38))
    flat_vector, _ = dexh13.to_jaas(flat, ("right",))
    closed = hand_keypoints(mano.to_jaas(as_mano, ("right",))[0][0, :54])
    opened = hand_keypoints(mano.to_jaas(mano.from_jaas(flat_vector, mask)[0], ("right",))[0][0, :54])
    for finger in ("index", "middle", "ring", "thumb"):
        tip = KEYPOINT_NAMES.index(f"{finger}_tip")
        reach_closed = np.linalg.norm(closed[tip] - closed[0])
        reach_open = np.linalg.norm(opened[tip] - opened[0])
        assert reach_closed < reach_open - 0.01, finger  # the tip came at least 1 cm closer to the wrist
    pinky = KEYPOINT_NAMES.index("pinky_tip")
    np.testing.assert_allclose(closed[pinky], opened[pinky], atol=1e-6)  # no pinky on DexH13: MANO's stays put


def test_mapping_file_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = shipped_mapping("dexh13").read_text()
    bad.write_text(text.replace("index.mcp.y", "index.knuckle.y"))
    with pytest.raises(InputError, match="unknown finger slot 'index.knuckle.y'"):
        load_mapping(bad)
    bad.write_text("name: x\n")
    with pytest.raises(InputError, match="missing keys"):
        load_mapping(bad)
    with pytest.raises(InputError, match="unknown embodiment 'shadow'"):
        get_embodiment("shadow")
    with pytest.raises(InputError, match="not found"):
        get_embodiment(f"hand:{tmp_path / 'none.yaml'}")
