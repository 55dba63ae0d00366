"""Kinematic descriptions: the DexH13 tree, its URDF in pytorch-kinematics and MuJoCo, and the numeric checks of
its JAAS mapping (flexion toward the palm, wrist frame, abduction sign) against the canonical hand."""

from __future__ import annotations

from importlib import resources

import mujoco
import numpy as np
import pytest
import pytorch_kinematics as pk
import torch
import yaml
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.description import Geom, Link, from_yaml, load_hand_description, rpy_to_matrix
from advdex_common.errors import InputError
from advdex_common.kinematics import KEYPOINT_NAMES, hand_keypoints
from advdex_common.skeleton import j0, mano_template

HANDS = resources.files("advdex_common").joinpath("data/hands")
SPEC = yaml.safe_load(HANDS.joinpath("dexh13.yaml").read_text())
TREE = load_hand_description("dexh13")
CHAIN = pk.build_chain_from_urdf(TREE.to_urdf()).to(dtype=torch.float64)
NAMES = CHAIN.get_joint_parameter_names()
PASSIVE = {"index_3": "index_2", "middle_3": "middle_2", "ring_3": "ring_2"}
FINGERS = ("index", "middle", "ring", "thumb")
# docs/embodiments.md, "DexH13": joint_0 origins in the palm frame
BASES = {
    "index": (0.13528, -0.0315, 0.00175),
    "middle": (0.13528, 0.0, 0.00175),
    "ring": (0.13528, 0.0315, 0.00175),
    "thumb": (0.039278, -0.0365, 0.00175),
}


def dexh13_fk(q: dict[str, float]) -> dict[str, np.ndarray]:
    """Link origins in the palm frame for actuated joint values q (others 0; passive joints follow 1:1)."""
    angles = {**q, **{passive: q.get(driver, 0.0) for passive, driver in PASSIVE.items()}}
    th = torch.tensor([[angles.get(name, 0.0) for name in NAMES]], dtype=torch.float64)
    return {link: frame.get_matrix()[0, :3, 3].numpy() for link, frame in CHAIN.forward_kinematics(th).items()}


def to_canonical(point_or_vector: np.ndarray, is_point: bool = True) -> np.ndarray:
    """Palm frame -> canonical wrist frame, by the wrist_frame of dexh13.yaml."""
    rotated = np.asarray(TREE.root_rotation) @ point_or_vector
    return rotated + np.asarray(TREE.root_xyz) if is_point else rotated


def tip_velocity(joint: str, q: dict[str, float]) -> np.ndarray:
    """d(fingertip)/d(joint) in the palm frame, by central differences."""
    tip, step = f"{joint.split('_')[0]}_tip", 1e-6
    plus, minus = dict(q), dict(q)
    plus[joint], minus[joint] = q.get(joint, 0.0) + step, q.get(joint, 0.0) - step
    return (dexh13_fk(plus)[tip] - dexh13_fk(minus)[tip]) / (2 * step)


def mano_tip_velocity(slot: str) -> np.ndarray:
    """d(fingertip)/d(slot) of the flat canonical right hand (wrist at J0, R = I), canonical frame."""
    finger, step = slot.split(".")[0], 1e-6
    hand = np.zeros(54)
    hand[0:3], hand[3:9] = j0(), [1, 0, 0, 0, 1, 0]
    k = jaas.HAND_SLOT_NAMES.index(slot)
    plus, minus = hand.copy(), hand.copy()
    plus[k], minus[k] = step, -step
    tip = KEYPOINT_NAMES.index(f"{finger}_tip")
    return (hand_keypoints(plus)[tip] - hand_keypoints(minus)[tip]) / (2 * step)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


# --- the DexH13 tree ---------------------------------------------------------------------------------------------


def test_actuated_joints_are_the_embodiment_joints_with_their_limits():
    assert [j.name for j in TREE.actuated_joints] == [j["name"] for j in SPEC["joints"]]
    for entry in SPEC["joints"]:
        joint = TREE.joint(entry["name"])
        assert (joint.lower, joint.upper, joint.axis) == (entry["lower"], entry["upper"], (0.0, 0.0, 1.0))
    for passive, driver in PASSIVE.items():
        joint = TREE.joint(passive)
        assert (joint.coupling.joint, joint.coupling.ratio, joint.lower, joint.upper) == (driver, 1.0, 0.0, 1.57)


def test_masses_sum_to_a_realistic_hand_mass():
    assert sum(link.mass for link in TREE.links) == pytest.approx(1.0, abs=0.01)
    assert TREE.root == "palm"


def test_urdf_loads_in_pytorch_kinematics_with_joints_and_limits():
    assert sorted(NAMES) == sorted([j["name"] for j in SPEC["joints"]] + list(PASSIVE))
    lower, upper = CHAIN.get_joint_limits()
    limits = {j.name: (j.lower, j.upper) for j in TREE.joints}
    for name, low, high in zip(NAMES, lower, upper, strict=True):
        assert (low, high) == pytest.approx(limits[name])


def test_urdf_loads_in_mujoco_with_joints_limits_and_couplings():
    model = mujoco.MjModel.from_xml_string(TREE.to_urdf())
    assert model.njnt == 16 and set(model.jnt_type.tolist()) == {int(mujoco.mjtJoint.mjJNT_HINGE)}
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        assert tuple(model.jnt_range[j]) == pytest.approx((TREE.joint(name).lower, TREE.joint(name).upper))
    couplings = set()
    for e in range(model.neq):
        assert model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT
        names = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in (model.eq_obj1id[e], model.eq_obj2id[e])
        ]
        couplings.add(tuple(names))
    assert couplings == set(PASSIVE.items())


def test_mujoco_and_pytorch_kinematics_agree_on_the_urdf():
    model = mujoco.MjModel.from_xml_string(TREE.to_urdf())
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = {j.name: rng.uniform(j.lower, j.upper) for j in TREE.actuated_joints}
        for j in range(model.njnt):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            data.qpos[model.jnt_qposadr[j]] = q.get(name, q.get(PASSIVE.get(name), 0.0))
        mujoco.mj_kinematics(model, data)
        expected = dexh13_fk(q)
        for b in range(1, model.nbody):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
            np.testing.assert_allclose(data.xpos[b], expected[name], atol=1e-6)


def test_zero_pose_puts_the_finger_bases_and_tips_where_the_reference_says():
    links = dexh13_fk({})
    for finger, base in BASES.items():
        np.testing.assert_allclose(links[f"{finger}_link_0"], base, atol=1e-9)
    for finger in ("index", "middle", "ring"):
        np.testing.assert_allclose(
            links[f"{finger}_tip"], np.add(BASES[finger], [0.040 + 0.030 + 0.012, 0, 0]), atol=1e-6
        )
    thumb_last = links["thumb_tip"] - links["thumb_link_3"]
    assert np.linalg.norm(thumb_last) == pytest.approx(0.012)


# --- the JAAS mapping, checked numerically ------------------------------------------------------------------------

FLEXION = ["index_1", "index_2", "middle_1", "middle_2", "ring_1", "ring_2", "thumb_1", "thumb_2", "thumb_3"]


@pytest.mark.parametrize("joint", FLEXION)
@pytest.mark.parametrize("bent", [0.0, 0.3, 0.6])
def test_positive_flexion_curls_the_fingertip_toward_the_palm(joint, bent):
    """The tip approaches a point 5 cm in front of the palm's centre (the palm normal is palm +z)."""
    q = {name: bent for name in FLEXION}
    tip = dexh13_fk(q)[f"{joint.split('_')[0]}_tip"]
    in_front_of_palm = np.array([0.09, 0.0, 0.05])
    assert unit(tip_velocity(joint, q)) @ unit(in_front_of_palm - tip) > 0.1


def test_wrist_frame_aligns_the_palm_with_the_canonical_hand():
    rotation = np.asarray(TREE.root_rotation)
    assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.linalg.det(rotation) == pytest.approx(1.0)
    links = dexh13_fk({})
    along_fingers = unit(links["middle_tip"] - links["middle_link_0"])
    palm_normal = unit(tip_velocity("middle_1", {}))  # where the fingers curl
    thumb_side = unit(links["index_link_0"] - links["ring_link_0"])
    np.testing.assert_allclose(to_canonical(along_fingers, is_point=False), [-1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(to_canonical(palm_normal, is_point=False), [0, -1, 0], atol=1e-6)
    np.testing.assert_allclose(to_canonical(thumb_side, is_point=False), [0, 0, 1], atol=1e-6)
    thumb = to_canonical(links["thumb_link_0"]) - to_canonical(links["middle_link_0"])
    assert thumb[2] > 0.03  # the thumb sits on the +Z side as MANO's does
    middle1 = mano_template().joints16[mano_template().joint_names16.index("middle1")] - j0()
    assert np.linalg.norm(to_canonical(links["middle_link_0"]) - middle1) < 1e-3


@pytest.mark.parametrize("finger", ["index", "middle", "ring"])
def test_positive_abduction_swings_toward_the_thumb_side_on_both_hands(finger):
    (entry,) = [j for j in SPEC["joints"] if j["name"] == f"{finger}_0"]
    (slot,) = entry["slots"]
    assert slot["slot"] == f"{finger}.mcp.y"
    assert mano_tip_velocity(f"{finger}.mcp.y")[2] > 0.05  # MANO: positive mcp.y -> toward +Z (thumb side)
    # DexH13: a positive JAAS slot means joint = slot / sign
    dexh13_velocity = to_canonical(tip_velocity(f"{finger}_0", {}), is_point=False) / slot["sign"]
    assert dexh13_velocity[2] > 0.05


@pytest.mark.parametrize("joint", [j["name"] for j in SPEC["joints"]])
def test_each_mapped_slot_moves_the_tip_like_the_joint(joint):
    """At rest, the joint and its first slot (signed) move the fingertip in similar canonical directions."""
    (entry,) = [j for j in SPEC["joints"] if j["name"] == joint]
    slot = entry["slots"][0]
    dexh13 = unit(to_canonical(tip_velocity(joint, {}), is_point=False) * slot.get("sign", 1))
    mano = unit(mano_tip_velocity(slot["slot"]))
    assert dexh13 @ mano > 0.5


def test_gripper_wrist_frame_is_a_proper_rotation_approaching_along_the_fingers():
    gripper = yaml.safe_load(HANDS.joinpath("gripper.yaml").read_text())["wrist_frame"]
    rotation = np.array(gripper["rotation"], float)
    assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation @ [0, 0, 1], [-1, 0, 0])  # approach axis: along the fingers
    np.testing.assert_allclose(rotation @ [0, 1, 0], [0, 0, 1])  # jaw opening: toward the thumb side
    np.testing.assert_allclose(rotation @ [1, 0, 0], [0, -1, 0])  # palm normal
    tree = load_hand_description("gripper")
    assert tree.root == "base" and [j.name for j in tree.actuated_joints] == ["width"]


# --- the description model and its YAML -------------------------------------------------------------------------


def test_segment_points_the_local_z_axis_from_start_to_end():
    geom = Geom.segment("capsule", 0.01, (0.0, 0.0, 0.0), (0.01, -0.02, 0.03))
    np.testing.assert_allclose(rpy_to_matrix(geom.rpy) @ [0, 0, 1], unit(np.array([0.01, -0.02, 0.03])))
    np.testing.assert_allclose(geom.xyz, [0.005, -0.01, 0.015])
    assert geom.size == pytest.approx((0.01, np.linalg.norm([0.01, -0.02, 0.03])))


def test_inertia_matches_what_mujoco_computes_from_the_same_geoms():
    rpy = (0.3, -0.4, 1.1)
    link = Link(
        "body",
        0.2,
        (
            Geom("box", (0.1, 0.04, 0.02), (0.01, 0, 0), rpy),
            Geom("capsule", (0.01, 0.05), (0, 0.02, 0.01), (0.5, 0.2, 0.0)),
            Geom("sphere", (0.015,), (-0.03, 0, 0)),
        ),
    )
    quat = {g: Rotation.from_euler("xyz", g.rpy).as_quat(scalar_first=True) for g in link.geoms}
    sizes = {"box": lambda s: np.divide(s, 2), "capsule": lambda s: (s[0], s[1] / 2), "sphere": lambda s: s}
    geoms = "".join(
        f'<geom type="{g.type}" size="{" ".join(map(str, sizes[g.type](g.size)))}" pos="{" ".join(map(str, g.xyz))}" '
        f'quat="{" ".join(map(str, quat[g]))}" density="1000"/>'
        for g in link.geoms
    )
    model = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody><body>{geoms}<freejoint/></body></worldbody></mujoco>")
    com, inertia = link.inertial()
    scale = link.mass / model.body_mass[1]  # MuJoCo used a uniform density; rescale to our mass
    np.testing.assert_allclose(com, model.body_ipos[1], atol=1e-9)
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(inertia)), np.sort(model.body_inertia[1] * scale), rtol=1e-6)


def write_hand(tmp_path, joints: list, kinematics: dict):
    path = tmp_path / "hand.yaml"
    path.write_text(yaml.safe_dump({"name": "toy", "joints": joints, "kinematics": kinematics}))
    return path


TOY_LINKS = [{"name": "base", "mass": 0.1, "geoms": [{"type": "sphere", "radius": 0.01}]}, {"name": "finger"}]


def test_yaml_angles_and_limits_from_the_joints_list(tmp_path):
    kinematics = {
        "links": TOY_LINKS,
        "joints": [{"name": "j", "parent": "base", "child": "finger", "rpy": ["-pi/2", 0, "0.5*pi"]}],
    }
    tree = from_yaml(write_hand(tmp_path, [{"name": "j", "lower": -0.5, "upper": 1.0}], kinematics))
    assert tree.joint("j").rpy == pytest.approx((-np.pi / 2, 0.0, np.pi / 2))
    assert (tree.joint("j").lower, tree.joint("j").upper) == (-0.5, 1.0)
    assert pk.build_chain_from_urdf(tree.to_urdf()).get_joint_parameter_names() == ["j"]


@pytest.mark.parametrize(
    ("joints", "kinematic_joint", "message"),
    [
        ([{"name": "j", "lower": 0, "upper": 1}], {"lower": 0, "upper": 1}, "takes its limits"),
        ([], {}, "needs 'lower' and 'upper'"),
        ([{"name": "other", "lower": 0, "upper": 1}], {"lower": 0, "upper": 1}, "not actuated joints"),
        ([], {"lower": 1, "upper": 0}, "above upper"),
        ([], {"lower": 0, "upper": 1, "axis": [0, 0, 2]}, "unit vector"),
        ([], {"lower": 0, "upper": 1, "coupled_to": "missing"}, "not another joint"),
        ([], {"lower": 0, "upper": 1, "stiffness": 3}, "unknown keys"),
        ([], {"lower": 0, "upper": 1, "rpy": ["pi/two", 0, 0]}, "expression like"),
    ],
)
def test_yaml_errors_name_what_is_wrong(tmp_path, joints, kinematic_joint, message):
    kinematics = {"links": TOY_LINKS, "joints": [{"name": "j", "parent": "base", "child": "finger", **kinematic_joint}]}
    with pytest.raises(InputError, match=message):
        from_yaml(write_hand(tmp_path, joints, kinematics))


def test_tree_errors(tmp_path):
    two_roots = {
        "links": TOY_LINKS + [{"name": "loose"}],
        "joints": [{"name": "j", "parent": "base", "child": "finger", "lower": 0, "upper": 1}],
    }
    with pytest.raises(InputError, match="one root"):
        from_yaml(write_hand(tmp_path, [], two_roots))
    duplicate = {"links": TOY_LINKS + [{"name": "finger"}], "joints": []}
    with pytest.raises(InputError, match="duplicate link"):
        from_yaml(write_hand(tmp_path, [], duplicate))
    bad_geom = {
        "links": [{"name": "base", "mass": 0.1, "geoms": [{"type": "box", "size": [0.1, 0, 0.1]}]}],
        "joints": [],
    }
    with pytest.raises(InputError, match="3 positive sizes"):
        from_yaml(write_hand(tmp_path, [], bad_geom))
    with pytest.raises(KeyError, match="no joint"):
        TREE.joint("pinky_0")
