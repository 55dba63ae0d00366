"""The scripted planner: each embodiment's pinch grip (solved from its kinematics) opens and closes about a
fixed centre and axis, a hand's wrap curls round a cylinder against its palm, grasps are put where asked, and
scripted trials succeed and are reproducible."""

from __future__ import annotations

import itertools
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial import Delaunay

from advdex_common import jaas, rotations
from advdex_common.embodiments import mano, mapped
from advdex_common.errors import InputError
from advdex_eval.env import TaskEnv
from advdex_eval.planner import ScriptedPolicy, plans
from advdex_eval.planner.grip import Posable, geom_reach, geom_spheres, grip, solve_grip, solver_sources
from advdex_eval.planner.skills import HAND_ROOM, Planner, round_outline
from advdex_eval.planner.wrap import HandSurface, polar, wrap
from advdex_eval.runner.execute import run_trial
from advdex_eval.runner.plan import Trial
from advdex_eval.runner.registry import PolicyContext, resolve_policy
from advdex_eval.sim import hand_model, mjcf
from advdex_eval.tasks import protocol
from advdex_eval.tasks.objects import CATALOGUE
from advdex_eval.tasks.state import hand_bodies

EMBODIMENTS = ("gripper", "dexh13", "mano")


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_the_grip_opens_about_a_fixed_centre_and_axis(embodiment):
    g = grip(embodiment)
    assert np.all(np.diff(g.apertures) >= -1e-3), "wider apertures come later"
    assert g.apertures[0] < 0.03 and g.max_aperture >= 0.075  # closes on a 3 cm object, opens over a 7 cm one
    assert abs(g.axis @ g.approach) < 1e-9 and np.isclose(np.linalg.norm(g.axis), 1.0)
    hand = Posable(embodiment)
    for aperture in (0.03, 0.06):
        thumb, fingers = hand.tips(g.posture(aperture))
        assert np.linalg.norm(fingers - thumb) == pytest.approx(aperture, abs=0.006)
        # the centre holds to a few mm (DexH13: 11 mm at 3 cm, where its thumb runs out of reach); centre_at
        # says where the tips' midpoint is
        assert np.linalg.norm((thumb + fingers) / 2 - g.centre) < 0.012
        assert (thumb + fingers) / 2 == pytest.approx(g.centre_at(aperture), abs=0.002)


def test_the_grip_is_cached_as_solved(tmp_path, monkeypatch):
    monkeypatch.setenv("ADVDEX_CACHE", str(tmp_path))
    solved = solve_grip("gripper")
    grip.cache_clear()
    try:
        first = grip("gripper")  # solves and writes the cache
        grip.cache_clear()
        cached = grip("gripper")  # reads it
    finally:
        grip.cache_clear()
    assert list(tmp_path.glob("grips/gripper-*.npz"))
    for a, b in ((solved, first), (solved, cached)):
        fields = ("apertures", "fingers", "centre", "axis", "midpoints", "depths")
        assert all(np.array_equal(getattr(a, f), getattr(b, f)) for f in fields)
        assert (a.reach, a.squeeze, a.embodiment) == (b.reach, b.squeeze, b.embodiment)


def test_the_grip_cache_is_keyed_by_the_code_the_solve_runs():
    # a grip solved by older rotations code (0.002 rad away) changed 3 of 20 human box_doll trials
    sources = set(solver_sources())
    for module in (rotations, jaas, mano, mapped, hand_model, mjcf):
        assert Path(module.__file__) in sources, module.__name__


@pytest.mark.parametrize("embodiment", ("dexh13", "mano"))
def test_the_opposed_thumb_stands_on_the_grip_axis_the_fingers_open(embodiment):
    g = grip(embodiment)
    opposed = g.thumb_opposed()
    thumb_slots = slice(0, 9)  # thumb.cmc, thumb.mcp, thumb.ip x 3 axes
    assert jaas.joint_index("thumb.cmc") == 0 and jaas.joint_index("thumb.ip") == 2
    assert np.array_equal(opposed[9:], g.open_fingers[9:])
    assert np.array_equal(opposed[thumb_slots], g.fingers[-1][thumb_slots])
    hand = Posable(embodiment)
    thumb, _ = hand.tips(opposed)
    off_axis = (thumb - g.centre) - ((thumb - g.centre) @ g.axis) * g.axis
    assert np.linalg.norm(off_axis) < 0.01  # flat, the human thumb stands 15 cm off to the side
    assert (thumb - g.centre) @ g.axis < -0.03  # on the thumb's side, clear of a 6 cm object


def test_a_ball_and_an_upright_can_are_round_a_doll_and_a_block_are_not():
    outline = {key: round_outline(CATALOGUE[key].points) for key in ("yellow_ball", "blue_can", "red_block", "doll")}
    assert outline == {"yellow_ball": True, "blue_can": True, "red_block": False, "doll": False}


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_the_grip_goes_where_it_is_asked(embodiment):
    env = TaskEnv("push_cube", embodiment, render=False)
    planner = Planner(env, grip(embodiment), np.random.default_rng(0))
    centre, yaw = np.array([0.1, -0.05, 0.04]), 0.7
    pose = planner.hand_at(centre, yaw, 0.05)
    assert pose.rotation @ planner.grip.centre_at(0.05) + pose.position == pytest.approx(centre)
    axis = pose.rotation @ planner.grip.axis
    assert axis == pytest.approx([np.cos(yaw), np.sin(yaw), 0.0], abs=1e-9)
    assert pose.rotation @ planner.grip.approach == pytest.approx([0.0, 0.0, -1.0], abs=1e-9)


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_the_fingers_reach_depth_at_past_the_grip_centre(embodiment):
    # MuJoCo's collision of the posed hand with the table is the judge: a grip centre this far over the table
    # (plus 2 mm) keeps every finger off it, 3 mm lower something touches it
    env = TaskEnv("press_button", embodiment, render=False)
    planner = Planner(env, grip(embodiment), np.random.default_rng(0))
    table = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_GEOM, "table")
    for aperture in (planner.grip.apertures[0], 0.04, 0.08):  # the solved range
        depth = planner.grip.depth_at(aperture)
        touches = [
            bool((hand_contacts(env, planner.hand_at([-0.1, 0.25, depth + gap], 0.3, aperture)) == table).any())
            for gap in (0.002, -0.003)
        ]
        assert touches == [False, True], (aperture, depth)


def hand_contacts(env: TaskEnv, pose) -> np.ndarray:
    """The geoms that the hand, posed at ``pose`` (a HandPose) in ``env``'s scene, touches (MuJoCo's collision)."""
    model, data, emb = env.model, env.data, env.embodiment
    native, _ = emb.hand_from_jaas(np.where(emb.hand_mask("right"), pose.row(), 0.0), "right")
    env.hand.set_native(data, native)
    mujoco.mj_forward(model, data)
    pairs = np.stack([data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]])
    on_hand = hand_bodies(model)[model.geom_bodyid[pairs]]
    return np.concatenate([pairs[1][on_hand[0] & ~on_hand[1]], pairs[0][on_hand[1] & ~on_hand[0]]])


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_a_side_grasp_comes_in_level_with_the_thumb_side_up(embodiment):
    env = TaskEnv("move_bottle", embodiment, render=False)
    planner = Planner(env, grip(embodiment), np.random.default_rng(0))
    centre, yaw = np.array([0.1, -0.05, 0.07]), -0.4
    pose = planner.hand_at(centre, yaw, 0.05, turn=planner.side_turn(yaw))
    assert pose.rotation @ planner.grip.centre_at(0.05) + pose.position == pytest.approx(centre)
    approach = pose.rotation @ planner.grip.approach
    assert approach == pytest.approx(planner.approach_of(yaw, side=True), abs=1e-9)
    assert abs(approach[2]) < 1e-9 and abs(approach @ [np.cos(yaw), np.sin(yaw), 0.0]) < 1e-9
    if planner.grip.wraps:  # canonical +Z (the thumb's side of the palm) up; a gripper's jaw axis is Z
        assert pose.rotation[2, 2] > 0.9


def test_the_human_hand_wraps_a_cylinder_against_its_palm_the_thumb_opposite_the_fingers():
    w = wrap("mano")
    assert w.closes.all() and w.holds(0.03) and not w.holds(0.06)  # solved for radii of 1-5 cm
    hand = Posable("mano")
    surface = HandSurface(hand)
    for radius in (0.02, 0.03):  # a bottle's (a wider cylinder is wrapped less far round)
        k = w.nearest(radius)
        hand.tips(w.posture(radius))
        centre, axis = w.centres[k], w.axes[k]
        assert abs(axis[1]) < 1e-9 and axis[2] > 0.9  # in the palm's plane, toward the thumb's side
        points, radii = surface.points()
        assert np.min(polar(points, centre, axis)[0] - radius - radii) > -0.002  # nothing inside it
        rho, angle, _ = polar(hand.data.site_xpos[list(surface.tips.values())], centre, axis)
        gaps = rho - radius - np.array(list(surface.tip_radius.values()))
        thumb = list(surface.tips).index("thumb")
        assert abs(gaps[thumb]) < 0.005 and np.degrees(angle[thumb]) == pytest.approx(-22, abs=10)
        fingers = np.degrees(np.delete(angle, thumb)) % 360
        assert np.all(fingers > 190) and np.median(fingers) > 210  # round past the side away from the wrist
        assert np.min(np.delete(gaps, thumb)) < 0.005  # and some of them on it


def test_the_dexh13s_thumb_cannot_close_a_wrap_round_a_bottle_and_a_gripper_has_none():
    assert wrap("gripper") is None
    assert not wrap("dexh13").holds(0.03)  # its thumb meets a 6 cm cylinder far above the fingers


def test_a_wrap_holds_an_upright_object_against_the_palm_where_it_is_asked():
    env = TaskEnv("move_bottle", "mano", render=False)
    planner = Planner(env, grip("mano"), np.random.default_rng(0), wrap("mano"))
    planner.yaw = -0.4
    axis_point, loose, closed = planner.wrap_at(np.array([0.1, -0.05, 0.07]), 0.03, bottom=0.0)
    pose = planner.held_at(axis_point, fingers=closed)
    rotation, point = planner.wrapped.rotation, planner.wrapped.point
    assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.linalg.det(rotation) == pytest.approx(1.0)
    assert rotation @ planner.wrap.axes[planner.wrap.nearest(0.03)] == pytest.approx([0, 0, 1], abs=1e-9)
    assert rotation @ -np.array([0.0, 1.0, 0.0]) == pytest.approx(planner.approach_of(-0.4, side=True), abs=1e-9)
    assert axis_point[:2] == pytest.approx([0.1, -0.05]) and axis_point[2] >= 0.07
    assert rotation @ point + pose.position == pytest.approx(axis_point)
    assert axis_point[2] + planner.wrap.lowest[planner.wrap.nearest(0.03)] >= 0.005 - 1e-9  # clear of the table
    planner.pose = pose
    assert planner.grip_centre() == pytest.approx(axis_point)  # place reads back where the object is held
    assert not np.array_equal(loose, closed)


def test_a_grip_too_narrow_for_the_dolls_arms_takes_a_narrow_section_the_human_hand_its_middle():
    env = TaskEnv("box_doll", "gripper", render=False)
    env.reset(protocol("box_doll", 0)[0])
    widths, offsets = {}, {}
    for embodiment in EMBODIMENTS:  # grips opening 8, 7.8 and 9.9 cm
        planner = Planner(env, grip(embodiment), np.random.default_rng(0))
        points = planner.points(env.info["target"], env.info["target_object"])
        centre, _, widths[embodiment] = planner.grasp_of(points)
        offsets[embodiment] = np.linalg.norm(centre[:2] - points[:, :2].mean(0))
    assert max(widths["gripper"], widths["dexh13"]) < 0.05 < 0.065 < widths["mano"]  # the arms: 7.4 cm across
    assert 0.015 < min(offsets["gripper"], offsets["dexh13"]) and max(offsets.values()) < 0.045
    assert offsets["mano"] < 0.025  # over the arms


@pytest.mark.parametrize("number", [1, 2, 8, 16, 17])  # three objects each, up to 7 cm across
def test_packing_puts_the_objects_apart_inside_the_basket(number):
    env = TaskEnv("grasp_multi", "mano", render=False)
    env.reset(protocol("grasp_multi", 0)[number])
    planner, targets, box = (
        Planner(env, grip("mano"), np.random.default_rng(0)),
        env.info["targets"],
        env.info["receptacle"],
    )
    lies, spots = plans.packing(planner, targets, targets, box)
    placed = []
    for target, lie, spot in zip(targets, lies, spots, strict=True):
        points = planner.points(target)[:, :2]
        placed.append(plans.turned(points - points.mean(0), plans.footprint(planner, target, None)[0], lie) + spot)
    gaps = plans.clearances(placed, np.asarray(box["inner"]))
    assert gaps.min() > 0.005  # 5 mm at least between any two and from every wall
    for a, b in itertools.combinations(placed, 2):  # no point of one inside the other's outline
        assert (Delaunay(a).find_simplex(b) < 0).all() and (Delaunay(b).find_simplex(a) < 0).all()


def test_packing_turns_a_doll_that_does_not_fit_as_it_lies_and_leaves_a_block():
    env = TaskEnv("box_doll", "mano", render=False)
    env.reset(protocol("box_doll", 0)[0])
    planner, box = Planner(env, grip("mano"), np.random.default_rng(0)), env.info["receptacle"]
    (lie,), spots = plans.packing(planner, [env.info["target"]], [env.info["target_object"]], box)
    assert lie is not None and abs(lie[int(np.argmax(box["inner"]))]) > 0.99 and np.allclose(spots, 0, atol=0.01)
    env = TaskEnv("grasp_single", "mano", render=False)
    env.reset(protocol("grasp_single", 0)[0])  # the red block
    planner = Planner(env, grip("mano"), np.random.default_rng(0))
    assert plans.packing(planner, [env.info["target"]], [env.info["target_object"]], env.info["receptacle"])[0] == [
        None
    ]


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_the_spheres_cover_each_collision_geom_within_a_few_millimetres(embodiment):
    # points drawn inside each geom lie in its spheres; along any direction they reach at most 5 mm past it (a
    # cylinder's stand out past its flat ends: only the cover is checked)
    g, hand, rng = grip(embodiment), Posable(embodiment), np.random.default_rng(0)
    model, data = hand.model, hand.data
    for k in (0, len(g.apertures) - 1):
        hand.tips(g.fingers[k])
        assert np.array_equal(geom_spheres(hand, model.geom_bodyid != hand.hand.root), g.spheres[k])
        for geom in np.where((model.geom_contype | model.geom_conaffinity).astype(bool))[0]:
            one = np.arange(model.ngeom) == geom
            spheres, size, kind = geom_spheres(hand, one), model.geom_size[geom], model.geom_type[geom]
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                local = rng.uniform(-size, size, (300, 3))
            else:  # a ball of the geom's radius round a point of its axis
                ball = rng.normal(size=(300, 3))
                ball *= size[0] * rng.uniform(0, 1, (300, 1)) ** (1 / 3) / np.linalg.norm(ball, axis=1, keepdims=True)
                axis = size[1] if kind != mujoco.mjtGeom.mjGEOM_SPHERE else 0.0
                local = ball + np.outer(rng.uniform(-axis, axis, 300), [0, 0, 1])
                if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                    local[:, 2] = np.clip(local[:, 2], -axis, axis)
            inside = local @ data.geom_xmat[geom].reshape(3, 3).T + data.geom_xpos[geom]
            gaps = np.linalg.norm(inside[:, None] - spheres[None, :, :3], axis=2) - spheres[None, :, 3]
            assert gaps.min(axis=1).max() <= 1e-12, model.geom(geom).name
            if kind != mujoco.mjtGeom.mjGEOM_CYLINDER:
                for direction in rng.normal(size=(20, 3)):
                    direction /= np.linalg.norm(direction)
                    loose = (spheres[:, :3] @ direction + spheres[:, 3]).max() - geom_reach(hand, direction, one)
                    assert -1e-12 <= loose < 0.005, model.geom(geom).name


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_a_pinch_beside_a_wall_comes_down_least_far_into_it(embodiment):
    # MuJoCo's collision of the opened hand, lowered onto the ball in steps, with the basket is the judge
    env = TaskEnv("grasp_multi", embodiment, render=False)
    env.reset(protocol("grasp_multi", 0)[8])  # the ball 1.1 cm from the basket's wall
    planner = Planner(env, grip(embodiment), np.random.default_rng(0))
    points, around = planner.points("yellow_ball"), planner.around("yellow_ball")
    centre, yaw, width = planner.grasp_of(points, around=around)
    yaws = np.radians(np.arange(0, 360, 15))
    depths = [planner.intrusion(centre, other, width, around) for other in yaws]
    assert planner.intrusion(centre, yaw, width, around) <= min(depths) + 1e-3
    assert max(depths) > HAND_ROOM + 0.004  # the wall is in the way at some yaws

    def strikes(yaw: float) -> bool:
        basket, opened = env.model.body("basket").id, planner.grip.posture(planner.opening(width))
        poses = [planner.hand_at(centre + [0, 0, height], yaw, fingers=opened) for height in np.arange(0, 0.1, 0.005)]
        return any((env.model.geom_bodyid[hand_contacts(env, pose)] == basket).any() for pose in poses)

    assert not strikes(yaw)
    assert strikes(yaws[int(np.argmax(depths))])


def scripted_trial(task: str, embodiment: str, number: int = 0) -> dict:
    env = TaskEnv(task, embodiment, render=False)
    policy = ScriptedPolicy(PolicyContext(embodiment, (task,), 10.0, 0))
    return run_trial(env, policy, Trial(number, number, protocol(task, 0)[number]), replan=8)


@pytest.mark.parametrize(
    ("task", "embodiment"),
    [
        ("grasp_single", "gripper"),
        ("pour_water", "gripper"),
        ("push_cube", "dexh13"),
        ("press_button", "mano"),
        ("move_bottle", "dexh13"),
        ("stack_bottle", "mano"),
        ("box_doll", "gripper"),
    ],
)
def test_scripted_trials_succeed(task, embodiment):
    record = scripted_trial(task, embodiment)
    assert record["status"] == "success", record["reason"]


def test_scripted_trials_are_reproducible():
    first, second = scripted_trial("push_cube", "gripper", 3), scripted_trial("push_cube", "gripper", 3)
    assert (first["status"], first["steps"], first["time"]) == (second["status"], second["steps"], second["time"])


def test_the_policy_is_registered_and_knows_its_tasks():
    assert resolve_policy("scripted").target == "advdex_eval.planner:ScriptedPolicy"
    with pytest.raises(InputError, match="no plan for juggle"):
        ScriptedPolicy(PolicyContext("gripper", ("juggle",), 10.0, 0))
