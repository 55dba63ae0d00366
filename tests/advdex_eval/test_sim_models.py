"""The simulated embodiments: structure of the generated MJCF, joint-space round trips through the simulator on
both hands, actuated motion, the passive DexH13 joints, the wrist drive, and fingertips against advdex-common's
own forward kinematics (one source of truth)."""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest
import pytorch_kinematics as pk
import torch
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments import get_embodiment
from advdex_common.embodiments.base import pose_to_native
from advdex_common.embodiments.mapped import NATIVE_MIRROR
from advdex_common.errors import InputError
from advdex_common.kinematics import JOINT_RANGES, KEYPOINT_NAMES, canonical_hand_description, hand_keypoints
from advdex_eval.sim import (
    EMBODIMENTS,
    IMPRATIO,
    PANDA,
    SKIN_TONES,
    TIMESTEP,
    HandModel,
    hand_description,
    hand_mjcf,
    hand_options,
    hand_spec,
)
from advdex_eval.sim.mjcf import COLLISION_GROUP, VISUAL_GROUP

SIDES = jaas.HANDS
STEPS_PER_CONTROL = 50  # 500 Hz physics, 10 Hz control
HINGE, SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
COUNTS = {  # joint type -> count, actuators, joint couplings
    "dexh13": ({HINGE: 16}, 13, 3),
    "mano": ({HINGE: 45}, 45, 0),
    "gripper": ({SLIDE: 2}, 1, 1),
}


def name(model: mujoco.MjModel, kind: mujoco.mjtObj, index: int) -> str:
    return mujoco.mj_id2name(model, kind, index)


@functools.cache
def hand_model(embodiment: str, side: str) -> tuple[mujoco.MjModel, HandModel]:
    model = hand_spec(embodiment, side).compile()
    return model, HandModel(model, embodiment, side)


def compiled(embodiment: str, side: str = "right") -> tuple[mujoco.MjModel, mujoco.MjData, HandModel]:
    """One hand's model (shared, read-only), a fresh MjData, and its HandModel."""
    model, hand = hand_model(embodiment, side)
    return model, mujoco.MjData(model), hand


def both_hands(embodiment: str) -> tuple[mujoco.MjModel, mujoco.MjData, list[HandModel]]:
    """A scene with the right and the left hand attached under prefixes, as a scene builder does."""
    scene = mujoco.MjSpec()
    hand_options(scene)
    for side in SIDES:
        scene.attach(hand_spec(embodiment, side), prefix=f"{side}/", frame=scene.worldbody.add_frame())
    model = scene.compile()
    return model, mujoco.MjData(model), [HandModel(model, embodiment, side, f"{side}/") for side in SIDES]


def joint_limits(embodiment: str, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the native joints (mano: the 45 Euler slots in JAAS order)."""
    tree = hand_description(embodiment, side)
    joints = (
        tree.actuated_joints
        if embodiment == "mano"
        else [tree.joint(n) for n in get_embodiment(embodiment).joint_names]
    )
    return np.array([j.lower for j in joints]), np.array([j.upper for j in joints])


def random_hand(embodiment: str, side: str, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
    """A JAAS hand the embodiment can take: any wrist pose, joints within their limits (shrunk by ``margin``)."""
    lower, upper = joint_limits(embodiment, side)
    q = rng.uniform(lower + margin * (upper - lower), upper - margin * (upper - lower))
    position, rotation = rng.normal(0.0, 0.3, 3), Rotation.random(random_state=rng).as_matrix()
    wrist = np.concatenate([position, rotation[:, 0], rotation[:, 1]])
    if embodiment == "mano":
        return np.concatenate([wrist, q])
    emb = get_embodiment(embodiment)
    hand = emb.hand_to_jaas(np.concatenate([position, Rotation.from_matrix(rotation).as_rotvec(), q]), side)
    hand[jaas.WRIST] = wrist  # the wrist slots exactly as drawn
    return hand


def native_of(embodiment: str, hand: np.ndarray, side: str) -> np.ndarray:
    return get_embodiment(embodiment).hand_from_jaas(hand, side)[0]


# --- structure ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_models_have_the_expected_joints_actuators_and_couplings(embodiment, side):
    model, _, _ = compiled(embodiment, side)
    joint_counts, n_actuators, n_couplings = COUNTS[embodiment]
    types = model.jnt_type.tolist()
    assert types.count(int(mujoco.mjtJoint.mjJNT_FREE)) == 1 and model.nmocap == 1
    assert {t: types.count(t) for t in set(types) - {int(mujoco.mjtJoint.mjJNT_FREE)}} == joint_counts
    assert model.nu == n_actuators
    equalities = model.eq_type.tolist()
    assert equalities.count(int(mujoco.mjtEq.mjEQ_JOINT)) == n_couplings
    assert equalities.count(int(mujoco.mjtEq.mjEQ_WELD)) == 1 and model.neq == n_couplings + 1
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and model.opt.impratio == IMPRATIO  # no creep


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_actuators_are_position_servos_whose_ctrlrange_is_the_joint_range(embodiment):
    model, _, _ = compiled(embodiment)
    tree = hand_description(embodiment)
    assert [name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu)] == [
        j.name for j in tree.actuated_joints
    ]
    for a in range(model.nu):
        joint = model.actuator_trnid[a, 0]
        assert model.actuator_ctrllimited[a] and model.jnt_limited[joint]
        np.testing.assert_array_equal(model.actuator_ctrlrange[a], model.jnt_range[joint])
        described = tree.joint(name(model, mujoco.mjtObj.mjOBJ_JOINT, joint))
        np.testing.assert_array_equal(model.jnt_range[joint], [described.lower, described.upper])
        assert model.actuator_biasprm[a, 1] == -model.actuator_gainprm[a, 0] < 0  # position servo: -kp * q


def test_human_hand_ranges_are_the_anatomical_table_mirrored_on_the_left():
    for side in SIDES:
        joints = canonical_hand_description(side).actuated_joints
        for k, joint in enumerate(jaas.JOINTS):
            for axis in range(3):
                lower, upper = JOINT_RANGES[joint][axis]
                if side == "left" and axis:
                    lower, upper = -upper, -lower
                assert (joints[3 * k + axis].lower, joints[3 * k + axis].upper) == (lower, upper)
    index_mcp = JOINT_RANGES["index.mcp"]
    assert index_mcp[2][1] > 1.4 and index_mcp[0][1] <= 0.2  # flexes 80+ degrees, hardly twists


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_adjacent_links_never_collide_and_the_rest_pose_is_free_of_contacts(embodiment, side):
    spec = hand_spec(embodiment, side)
    model = spec.compile()
    excluded = {frozenset((e.bodyname1, e.bodyname2)) for e in spec.excludes}
    for body in range(2, model.nbody):  # world and the mocap target have no parent link
        parent = model.body_parentid[body]
        if parent:
            pair = frozenset(name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in (body, parent))
            assert pair in excluded
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_visual_and_collision_geoms_are_separate_and_fingertips_grip(embodiment):
    model, _, _ = compiled(embodiment)
    visual = model.geom_group == VISUAL_GROUP
    collision = model.geom_group == COLLISION_GROUP
    assert np.all(visual | collision) and visual.sum() == collision.sum()
    assert not model.geom_contype[visual].any() and not model.geom_conaffinity[visual].any()
    assert model.geom_contype[collision].all() and model.geom_conaffinity[collision].all()
    tips = collision & (model.geom_condim == 4)
    assert tips.sum() == {"dexh13": 4, "mano": 5, "gripper": 2}[embodiment]
    assert model.geom_friction[tips, 0].min() > model.geom_friction[collision & ~tips, 0].max()


def test_appearance_is_robot_grey_skin_or_metal():
    def rgba(embodiment, tone=0):
        model = hand_spec(embodiment, skin_tone=tone).compile()
        return model.mat_rgba[model.geom_matid[model.geom_group == VISUAL_GROUP][0]]

    assert np.ptp(rgba("dexh13")[:3]) < 0.1 and np.ptp(rgba("gripper")[:3]) < 0.1  # greys
    tones = [rgba("mano", tone) for tone in range(len(SKIN_TONES))]
    assert all(t[0] > t[1] > t[2] for t in tones) and len({tuple(t) for t in tones}) == len(SKIN_TONES)
    with pytest.raises(InputError, match="skin_tone"):
        hand_mjcf("mano", skin_tone=len(SKIN_TONES))


# --- joint space ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_jaas_round_trip_through_the_simulator_on_both_hands(embodiment):
    emb = get_embodiment(embodiment)
    model, data, hands = both_hands(embodiment)
    rng = np.random.default_rng(0)
    for _ in range(20):
        vector = np.concatenate([random_hand(embodiment, side, rng) for side in SIDES])
        native, report = emb.from_jaas(vector)
        assert report.total == 0
        for k, hand in enumerate(hands):
            hand.set_native(data, native[k * emb.native_dim : (k + 1) * emb.native_dim])
        mujoco.mj_forward(model, data)
        back, mask = emb.to_jaas(np.concatenate([hand.read_native(data) for hand in hands]))
        np.testing.assert_allclose(back, np.where(mask, vector, 0.0), atol=1e-5)


@pytest.mark.parametrize("embodiment", ["dexh13", "gripper"])
def test_read_native_gives_the_wrist_as_pose_to_native_does(embodiment):
    """read_native takes a robot's wrist rotation vector from MuJoCo's quaternion (mju_quat2Vel): the same
    vector as pose_to_native on the body's matrix, for any rotation, half turns and near-identity included."""
    model, data, hand = compiled(embodiment)
    rng = np.random.default_rng(1)
    rotations = Rotation.random(40, random_state=2)
    axes = rng.normal(size=(8, 3))
    near = [a / np.linalg.norm(a) * angle for a in axes for angle in (np.pi - 1e-9, 1e-9, 0.0)]
    for rotvec in [*rotations.as_rotvec(), *near]:
        native = np.concatenate([rng.normal(0.0, 0.1, 3), rotvec, hand.embodiment.lower])
        hand.set_native(data, native)
        mujoco.mj_forward(model, data)
        expected = pose_to_native(data.xmat[hand.root].reshape(3, 3), data.xpos[hand.root])
        read = hand.read_native(data)
        assert np.linalg.norm(read[3:6]) <= np.pi + 1e-12
        assert Rotation.from_rotvec(read[3:6]).approx_equal(Rotation.from_rotvec(rotvec), atol=1e-9)
        if np.linalg.norm(rotvec) < np.pi - 1e-6:  # at a half turn either of the two vectors is right
            np.testing.assert_allclose(read[:6], expected, atol=1e-12)


def contact_free_target(embodiment: str, side: str, rng: np.random.Generator) -> np.ndarray:
    """A random native pose, joints inside their limits, whose fingers do not touch each other."""
    model, data, hand = compiled(embodiment, side)
    while True:
        hand_jaas = random_hand(embodiment, side, rng, margin=0.1)
        hand_jaas[jaas.WRIST_T] = rng.normal(0.0, 0.05, 3)
        native = native_of(embodiment, hand_jaas, side)
        hand.set_native(data, native)
        mujoco.mj_forward(model, data)
        if data.ncon == 0:
            return native


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_commanded_poses_are_reached_within_a_second(embodiment, side):
    model, data, hand = compiled(embodiment, side)
    emb = get_embodiment(embodiment)
    rng = np.random.default_rng(1)
    joint_tolerance = 1e-3 if embodiment == "gripper" else 0.03  # m / rad: the servos hold against gravity
    for _ in range(2):
        start, target = (contact_free_target(embodiment, side, rng) for _ in range(2))
        hand.set_native(data, start)
        hand.command(data, target)
        mujoco.mj_step(model, data, nstep=int(1.0 / TIMESTEP))
        reached, wanted = (emb.hand_to_jaas(n, side) for n in (hand.read_native(data), target))
        np.testing.assert_allclose(reached[jaas.WRIST_T], wanted[jaas.WRIST_T], atol=2e-3)
        np.testing.assert_allclose(reached[jaas.WRIST_R6D], wanted[jaas.WRIST_R6D], atol=1e-2)
        if embodiment == "mano":
            np.testing.assert_allclose(reached[jaas.FINGER_JOINTS], wanted[jaas.FINGER_JOINTS], atol=joint_tolerance)
        else:
            np.testing.assert_allclose(hand.read_native(data)[6:], target[6:], atol=joint_tolerance)


def test_wrist_follows_10_hz_commands_within_a_centimetre():
    model, data, hand = compiled("dexh13")
    native = np.zeros(19)
    hand.set_native(data, native)
    errors = []
    for step in range(20):  # 0.3 m/s along a circle, turning at 1 rad/s
        angle = 0.1 * (step + 1)
        native[0:3] = 0.3 * np.array([np.sin(angle), 1 - np.cos(angle), 0.2 * angle])
        native[3:6] = [0.0, 0.0, angle]
        hand.command(data, native)
        mujoco.mj_step(model, data, nstep=STEPS_PER_CONTROL)
        errors.append(np.linalg.norm(hand.read_native(data)[0:3] - native[0:3]))
    assert max(errors) < 0.01


# --- motion limits (sim.limits): the wrist as a Panda's end effector, the fingers at their actuators' speed --------

PERIOD = STEPS_PER_CONTROL * TIMESTEP  # one control step, 0.1 s
FINGER_SPEEDS = {"dexh13": 4.0, "mano": 6.0, "gripper": 0.2}  # rad/s (gripper: m/s of width), the descriptions'


def test_the_arm_limits_clip_a_jumping_target():
    # a target 1 m away at every step: from rest the arm gains at most 13 m/s^2 x 0.1 s, then moves at 1.7 m/s
    model, data, hand = compiled("dexh13")
    hand.set_native(data, np.zeros(19))
    jump = np.zeros(19)
    jump[0] = 1.0
    moves, speeds = [], []
    for _ in range(4):
        before = data.mocap_pos[hand.mocap].copy()
        clipping = hand.drive(model, data, jump, STEPS_PER_CONTROL)
        assert clipping.clipped and clipping.finger_speed == 0
        # requested / allowed: the metres left to go over the 0.17 m a step may go
        assert clipping.wrist_speed == pytest.approx((1.0 - before[0]) / (PANDA.speed * PERIOD), rel=1e-6)
        moves.append(np.linalg.norm(data.mocap_pos[hand.mocap] - before))
        speeds.append(np.linalg.norm(data.qvel[hand.free_dof : hand.free_dof + 3]))
    assert moves[0] == pytest.approx(PANDA.acceleration * PERIOD * PERIOD, rel=1e-6)  # 0.13 m: from rest
    np.testing.assert_allclose(moves[1:], PANDA.speed * PERIOD, rtol=1e-9)  # 0.17 m a step: 1.7 m/s
    assert max(speeds) < 1.05 * PANDA.speed


def test_the_arm_limits_clip_a_jumping_turn_and_a_reversal():
    model, data, hand = compiled("gripper")
    hand.set_native(data, np.zeros(7))
    turn = np.zeros(7)
    turn[3:6] = [0.0, 0.0, 3.0]  # 3 rad about z at once
    for k in range(1, 4):
        clipping = hand.drive(model, data, turn, STEPS_PER_CONTROL)
        assert clipping.wrist_speed == pytest.approx((3.0 - PANDA.angular_speed * PERIOD * (k - 1)) / 0.25)
        w, z = data.mocap_quat[hand.mocap][[0, 3]]  # the target turned about z by 0.25 rad a step
        assert 2 * np.arctan2(z, w) == pytest.approx(PANDA.angular_speed * PERIOD * k, rel=1e-9)
    # moving at 1.2 m/s (within the limits), a reversal is braked at 13 m/s^2 from the wrist's speed now
    hand.set_native(data, np.zeros(7))
    target = np.zeros(7)
    for _ in range(5):
        target[0] += 0.12
        assert not hand.drive(model, data, target, STEPS_PER_CONTROL).clipped
    speed = data.qvel[hand.free_dof]
    assert speed == pytest.approx(1.2, rel=0.15)
    target[0] -= 0.12
    clipping = hand.drive(model, data, target, STEPS_PER_CONTROL)
    assert clipping.wrist_acceleration == pytest.approx((speed + 1.2) / (PANDA.acceleration * PERIOD), rel=1e-3)
    went = data.mocap_pos[hand.mocap][0] - (target[0] + 0.12)
    assert went == pytest.approx((speed - PANDA.acceleration * PERIOD) * PERIOD, rel=1e-6)


def test_a_slow_target_is_not_clipped_at_all():
    # 0.3 m/s along a circle, turning at 1 rad/s, fingers at 2 rad/s: within every limit, every step ends on its
    # command (to the ramp's rounding)
    model, data, hand = compiled("dexh13")
    native = np.zeros(19)
    hand.set_native(data, native)
    _, reference, _ = compiled("dexh13")
    for step in range(20):
        angle = 0.1 * (step + 1)
        native[0:3] = 0.3 * np.array([np.sin(angle), 1 - np.cos(angle), 0.2 * angle])
        native[3:6] = [0.0, 0.0, angle]
        native[7] = 0.2 * (step + 1) if step < 7 else 1.4
        clipping = hand.drive(model, data, native, STEPS_PER_CONTROL)
        assert not clipping.clipped and max(clipping) < 0.8, clipping
        hand.command(reference, native)
        for ours, commanded in zip(hand.targets(data), hand.targets(reference), strict=True):
            np.testing.assert_allclose(ours, commanded, rtol=0, atol=1e-12)


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_finger_targets_beyond_the_actuators_speed_are_clipped(embodiment):
    # every control asked to its upper limit in one step from 0: those further than a step's reach move by it
    model, data, hand = compiled(embodiment)
    np.testing.assert_array_equal(hand.limits.finger_speeds, FINGER_SPEEDS[embodiment])
    start = hand.targets(data)
    upper = model.actuator_ctrlrange[hand.ctrl, 1]
    reach = FINGER_SPEEDS[embodiment] * PERIOD
    assert (upper > reach).any()
    (_, _, limited), clipping = hand.limits.limit(start, (*start[:2], upper), np.zeros(6), PERIOD)
    np.testing.assert_allclose(limited, np.minimum(upper, reach), rtol=1e-12)
    assert clipping.finger_speed == pytest.approx(upper.max() / reach) and clipping.wrist_speed == 0
    if embodiment != "mano":  # the robots' native joints are their controls: the same through drive
        native = np.concatenate([np.zeros(6), upper])
        assert hand.drive(model, data, native, STEPS_PER_CONTROL) == clipping
        np.testing.assert_allclose(hand.targets(data)[2], np.minimum(upper, reach), rtol=1e-12)


def test_passive_dexh13_joints_follow_joint_2():
    model, data, hand = compiled("dexh13")
    names = hand_description("dexh13").joint
    target = np.zeros(19)
    target[6:] = [0.2, 0.9, 1.2, 0.0, 0.6, 0.8, -0.2, 0.3, 0.4, 0.0, 0.2, 0.2, 0.2]
    hand.set_native(data, np.zeros(19))
    hand.command(data, target)
    for _ in range(10):
        mujoco.mj_step(model, data, nstep=STEPS_PER_CONTROL)
        for finger in ("index", "middle", "ring"):
            driver, passive = (data.joint(f"{finger}_{k}").qpos[0] for k in (2, 3))
            assert passive == pytest.approx(names(f"{finger}_3").coupling.ratio * driver, abs=5e-3)
    assert data.joint("index_3").qpos[0] == pytest.approx(1.2, abs=0.03)


# --- one source of truth: the simulator's fingertips are advdex-common's ----------------------------------------


@functools.cache
def urdf_chain(embodiment: str) -> pk.Chain:
    return pk.build_chain_from_urdf(hand_description(embodiment).to_urdf()).to(dtype=torch.float64)


def urdf_tips(embodiment: str, q: dict[str, float]) -> dict[str, np.ndarray]:
    """Tip link positions of the right-hand URDF (pytorch-kinematics) in the native wrist frame."""
    chain = urdf_chain(embodiment)
    angles = torch.tensor([[q[n] for n in chain.get_joint_parameter_names()]], dtype=torch.float64)
    frames = chain.forward_kinematics(angles)
    return {link: frame.get_matrix()[0, :3, 3].numpy() for link, frame in frames.items() if link.endswith("_tip")}


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("embodiment", ["dexh13", "gripper"])
def test_robot_fingertips_match_the_urdf_and_left_is_the_mirror_image(embodiment, side):
    model, data, hand = compiled(embodiment, side)
    tree = hand_description(embodiment)
    rng = np.random.default_rng(2)
    for _ in range(5):
        native = native_of(embodiment, random_hand(embodiment, side, rng), side)
        hand.set_native(data, native)
        mujoco.mj_forward(model, data)
        q = dict(zip(get_embodiment(embodiment).joint_names, native[6:], strict=True))
        q |= {j.name: j.coupling.ratio * q[j.coupling.joint] + j.coupling.offset for j in tree.joints if j.coupling}
        rotation, position = Rotation.from_rotvec(native[3:6]).as_matrix(), native[0:3]
        mirror = np.eye(3) if side == "right" else NATIVE_MIRROR
        for tip, point in urdf_tips(embodiment, q).items():
            np.testing.assert_allclose(data.site(tip).xpos, position + rotation @ mirror @ point, atol=1e-6)


def test_gripper_width_is_the_distance_between_the_pads_around_the_tool_centre_point():
    model, data, hand = compiled("gripper")
    for width in (0.0, 0.03, 0.08):
        hand.set_native(data, [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, width])
        mujoco.mj_forward(model, data)
        a, b = data.site("finger_a_tip").xpos, data.site("finger_b_tip").xpos
        assert np.linalg.norm(a - b) == pytest.approx(width, abs=1e-9)
        np.testing.assert_allclose((a + b) / 2, [0.1, 0.2, 0.3], atol=1e-9)
        np.testing.assert_allclose(a - b, [0.0, width, 0.0], atol=1e-9)  # the jaw opens along native +y


@pytest.mark.parametrize("side", SIDES)
def test_human_keypoints_match_hand_keypoints(side):
    model, data, hand = compiled("mano", side)
    rng = np.random.default_rng(3)
    for _ in range(5):
        jaas_hand = random_hand("mano", side, rng)
        hand.set_native(data, native_of("mano", jaas_hand, side))
        mujoco.mj_forward(model, data)
        simulated = [
            data.site(point).xpos if point.endswith("_tip") else data.body(point).xpos for point in KEYPOINT_NAMES
        ]
        np.testing.assert_allclose(simulated, hand_keypoints(jaas_hand, side), atol=1e-6)


def tip_velocities(side: str, native: np.ndarray, joint: int) -> tuple[np.ndarray, np.ndarray]:
    """d(tip)/d(native joint) of the simulated DexH13 and of the human hand under the mapped JAAS slots."""
    emb = get_embodiment("dexh13")
    model, data, hand = compiled("dexh13", side)
    finger = emb.joint_names[joint].split("_")[0]
    moved = native.copy()
    moved[6 + joint] += 1e-4
    robot, human = [], []
    for pose in (native, moved):
        hand.set_native(data, pose)
        mujoco.mj_forward(model, data)
        robot.append(data.site(f"{finger}_tip").xpos.copy())
        human.append(hand_keypoints(emb.hand_to_jaas(pose, side), side)[KEYPOINT_NAMES.index(f"{finger}_tip")])
    return robot[1] - robot[0], human[1] - human[0]


def test_left_dexh13_moves_its_fingertips_like_the_left_human_hand_as_the_right_does():
    """Per joint, the cosine between the simulated DexH13 tip velocity and the human hand's under the mapped JAAS
    slots is the same on both sides: the mirrored model agrees with JAAS's left-hand convention."""
    native = np.zeros(19)
    native[6:] = [0.0, 0.3, 0.3, 0.0, 0.3, 0.3, 0.0, 0.3, 0.3, 0.0, 0.3, 0.3, 0.3]
    for joint in range(13):
        cosines = []
        for side in SIDES:
            robot, human = tip_velocities(side, native, joint)
            cosines.append(robot @ human / np.linalg.norm(robot) / np.linalg.norm(human))
        assert cosines[1] == pytest.approx(cosines[0], abs=1e-3) and cosines[0] > 0.4
