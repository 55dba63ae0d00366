"""The simulated tasks: registry and protocol, every task built for every embodiment and variant, reset
determinism, the object sets, and each success test on hand-placed (teleported) states."""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # as test_env: whichever test module imports mujoco first picks GL

import functools
import json
import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from advdex_common.errors import InputError
from advdex_eval.sim import EMBODIMENTS, IMPRATIO, HandModel, hand_description
from advdex_eval.sim.render import QUALITY
from advdex_eval.tasks import HUMAN_ONLY_TASKS, SEEN_TASKS, TASKS, VARIANTS, TrialSpec, get_task, protocol
from advdex_eval.tasks import objects as catalogue
from advdex_eval.tasks.geometry import euler_quat
from advdex_eval.tasks.press_button import JOINT
from advdex_eval.tasks.regions import TABLE
from advdex_eval.tasks.scene import HAND_PREFIX, HOME_POSITION, home_native
from advdex_eval.tasks.stack_bottle import REST_S
from advdex_eval.tasks.state import body_id, hand_bodies, pose, set_pose, support


@functools.cache
def compiled(task: str, embodiment: str = "dexh13", variant: str = "default", seed: int = 7) -> mujoco.MjModel:
    return get_task(task).build(embodiment, variant, 32, np.random.default_rng(seed)).compile()


def reset(task: str, region: int = 0, seed: int = 7, embodiment: str = "dexh13", variant: str = "default"):
    """(model, data, info) of a fresh trial: build and reset draw from one rng, as TaskEnv does."""
    rng = np.random.default_rng(seed)
    model = compiled(task, embodiment, variant, seed)
    get_task(task).build(embodiment, variant, 32, rng)  # advance rng past the build's draws
    data = mujoco.MjData(model)
    return model, data, get_task(task).reset(model, data, rng, region)


def free_objects(model: mujoco.MjModel) -> list[str]:
    """Names of the bodies with a free joint, the hand excluded."""
    bodies = model.jnt_bodyid[model.jnt_type == mujoco.mjtJoint.mjJNT_FREE]
    return [model.body(b).name for b in bodies if not model.body(b).name.startswith(HAND_PREFIX)]


def object_qpos(model, data) -> np.ndarray:
    """qpos of every joint but the hand's."""
    hand, sizes = hand_bodies(model), {0: 7, 1: 4, 2: 1, 3: 1}  # free, ball, slide, hinge
    joints = [j for j in range(model.njnt) if not hand[model.jnt_bodyid[j]]]
    return np.concatenate([data.qpos[model.jnt_qposadr[j] :][: sizes[int(model.jnt_type[j])]] for j in joints])


def settle(model, data, info, task: str, seconds: float) -> None:
    """Step the physics in 0.1 s control steps with the hand held where it is, updating the task's monitor."""
    for _ in range(round(seconds / 0.1)):
        mujoco.mj_step(model, data, nstep=50)
        get_task(task).update(model, data, info)


def check(task: str, model, data, info, expected: bool, reason: str | None = None) -> None:
    mujoco.mj_forward(model, data)
    ok, why = get_task(task).success(model, data, info)
    assert ok is expected, why
    if reason is not None:
        assert reason in why


# ------------------------------------------------------------------------------------------ registry, protocol


def test_registry():
    assert set(TASKS) == set(SEEN_TASKS) | set(HUMAN_ONLY_TASKS) and len(TASKS) == 9
    assert VARIANTS == ("default", "unseen_objects", "unseen_env", "omnishare_unseen", "hoi4d")
    assert all(task.time_limit_s > 0 and set(task.variants) <= set(VARIANTS) for task in TASKS.values())
    with pytest.raises(InputError, match="grasp_single, grasp_multi"):
        get_task("juggle")


def test_protocol_is_4_regions_by_5_seeded_configurations():
    trials = protocol("push_cube", seed=3)
    assert len(trials) == 20 and all(isinstance(t, TrialSpec) for t in trials)
    assert [t.region for t in trials] == [r for r in range(4) for _ in range(5)]
    assert len({t.seed for t in trials}) == 20
    assert trials == protocol("push_cube", seed=3)
    assert [t.seed for t in protocol("push_cube", seed=4)] != [t.seed for t in trials]
    assert [t.seed for t in protocol("pour_water", seed=3)] != [t.seed for t in trials]
    assert [t.seed for t in protocol("grasp_single", 3, "unseen_env")] == [t.seed for t in protocol("grasp_single", 3)]
    with pytest.raises(InputError, match="variant"):
        protocol("push_cube", variant="unseen_objects")


# ------------------------------------------------------------------------------------------ building, resetting


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
@pytest.mark.parametrize("task", list(TASKS))
def test_every_task_builds_and_resets_for_every_embodiment(task, embodiment):
    model, data, info = reset(task, region=2, embodiment=embodiment)
    assert data.time == 0.0 and model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and model.opt.impratio == IMPRATIO
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "main") >= 0
    assert {name: getattr(model.vis.quality, name) for name in QUALITY} == QUALITY
    hand = HandModel(model, embodiment, "right", HAND_PREFIX)
    wrist = [hand.embodiment.hand_to_jaas(n, "right")[:9] for n in (hand.read_native(data), home_native(embodiment))]
    np.testing.assert_allclose(*wrist, atol=5e-3)  # at home (the wrist's JAAS slots: axis-angle is ambiguous at pi)
    for name in free_objects(model):  # settled on the table, at rest
        position = data.xpos[body_id(model, name)]
        assert np.all(position[:2] > TABLE[0]) and np.all(position[:2] < TABLE[1]) and -0.002 < position[2] < 0.2, name
        assert np.abs(data.qvel[model.jnt_dofadr[model.body_jntadr[body_id(model, name)]] :][:6]).max() < 0.05, name
    assert "{" not in get_task(task).instruction(info)
    json.dumps(info)  # plain data
    points, body = get_task(task).target_points(info)
    assert points.shape == (1024, 3) and points.dtype == np.float32 and body_id(model, body) >= 0
    assert get_task(task).success(model, data, info)[0] is False


@pytest.mark.parametrize("task", list(TASKS))
def test_every_variant_builds(task):
    for variant in VARIANTS:
        if variant in get_task(task).variants:
            model, data, info = reset(task, region=1, variant=variant)
            assert info["variant"] == variant
            assert len(info["distractors"]) == (2 if variant in ("unseen_env", "hoi4d") else 0)
        else:
            with pytest.raises(InputError, match="no variant"):
                compiled(task, variant=variant)


def test_variants_change_the_look_and_the_objects():
    def camera(model):
        return model.cam_pos[0].copy(), model.cam_quat[0].copy()

    default, shifted = compiled("grasp_single"), compiled("grasp_single", variant="unseen_env")
    offset = np.linalg.norm(camera(shifted)[0] - camera(default)[0])
    angle = np.degrees(
        (
            Rotation.from_quat(camera(shifted)[1], scalar_first=True).inv()
            * Rotation.from_quat(camera(default)[1], scalar_first=True)
        ).magnitude()
    )
    assert 0.02 < offset < 0.1 and 2 < angle < 10
    assert not np.allclose(default.tex_data, shifted.tex_data[: default.tex_data.size])
    # the hoi4d look gives the human hand another skin tone
    rgba = {v: compiled("grasp_single", "mano", v).mat_rgba[-1] for v in ("default", "hoi4d")}
    assert not np.allclose(rgba["default"], rgba["hoi4d"])
    # every thing has its own key, and the object sets are disjoint
    things = [v for v in vars(catalogue).values() if isinstance(v, catalogue.Thing)]
    assert len(catalogue.CATALOGUE) == len(things) + sum(len(g) for g in catalogue.GRASP_SETS.values()) + len(
        catalogue.DISTRACTORS
    )
    keys = [
        {t.key for t in group}
        for group in (catalogue.SEEN, catalogue.UNSEEN_OBJECTS, catalogue.OMNISHARE_UNSEEN, catalogue.DISTRACTORS)
    ]
    assert sum(map(len, keys)) == len(set().union(*keys))
    for variant, group in catalogue.GRASP_SETS.items():
        _, _, info = reset("grasp_single", variant=variant)
        assert info["target"] in {t.key for t in group}


def test_graspable_sizes_and_masses():
    for thing in (
        *catalogue.SEEN,
        *catalogue.UNSEEN_OBJECTS,
        *catalogue.OMNISHARE_UNSEEN,
        catalogue.CUP,
        catalogue.BOTTLE,
        catalogue.DOLL,
        catalogue.CUBE,
        catalogue.STICK,
    ):
        extents = thing.mesh.extents
        assert extents.min() <= 0.08 and extents.max() <= 0.25, thing.key  # the gripper's jaw fits across
        assert 0.05 <= thing.mass <= 0.3, thing.key


def test_reset_is_deterministic():
    for task in ("pour_water", "grasp_multi", "tool_use"):
        first, second = reset(task, 3, seed=11), reset(task, 3, seed=11)
        np.testing.assert_array_equal(first[1].qpos, second[1].qpos)
        assert first[2] == second[2]
        a, b = object_qpos(*first[:2]), object_qpos(*reset(task, 3, seed=12)[:2])
        assert a.shape != b.shape or not np.allclose(a, b)


def test_same_seed_places_objects_alike_for_every_embodiment_and_look():
    placements = [object_qpos(*reset("stack_bottle", 1, seed=5, embodiment=e)[:2]) for e in EMBODIMENTS]
    for placement in placements[1:]:
        np.testing.assert_allclose(placement, placements[0], atol=1e-4)
    default, shifted = reset("push_cube", 2, seed=5), reset("push_cube", 2, seed=5, variant="unseen_env")
    np.testing.assert_allclose(shifted[2]["goal"]["pos"], default[2]["goal"]["pos"])


def test_regions_are_the_workspace_quadrants():
    for region in range(4):
        model, data, _ = reset("push_cube", region)
        x, y = data.xpos[body_id(model, "cube")][:2]
        assert (x > 0.18) == (region // 2 == 1) and (y > 0) == (region % 2 == 1)
    with pytest.raises(InputError, match="region"):
        reset("push_cube", 4)


# ------------------------------------------------------------------------------------------ success tests


def test_grasp_single_in_the_box_counts_on_the_rim_does_not():
    model, data, info = reset("grasp_single")
    target, box = catalogue.CATALOGUE[info["target"]], np.array(info["receptacle"]["pos"])
    check("grasp_single", model, data, info, False, "not in the box")
    set_pose(model, data, target.key, box + [0.0, 0.0, 0.004 + target.rest_z])
    check("grasp_single", model, data, info, True)
    rim = box + [catalogue.BOX_INNER[0] + 0.003, 0.0, catalogue.BOX_HEIGHT + target.rest_z]
    set_pose(model, data, target.key, rim)
    check("grasp_single", model, data, info, False, "not in the box")
    # in the box but the hand still touches it
    set_pose(model, data, target.key, box + [0.0, 0.0, 0.004 + target.rest_z])
    hand = HandModel(model, "dexh13", "right", HAND_PREFIX)
    native = home_native("dexh13")
    native[:3] = box + [-0.03, 0.0, 0.004 + 2 * target.rest_z + 0.012]  # the palm rests on top of it
    hand.set_native(data, native)
    check("grasp_single", model, data, info, False, "still held")


def test_grasp_multi_needs_every_object():
    model, data, info = reset("grasp_multi")
    basket = np.array(info["receptacle"]["pos"])
    offsets = ([-0.04, -0.05], [0.04, 0.05], [0.04, -0.05])
    for key, offset in zip(info["targets"][:-1], offsets, strict=False):
        set_pose(model, data, key, basket + [*offset, 0.004 + catalogue.CATALOGUE[key].rest_z])
    n = len(info["targets"])
    check("grasp_multi", model, data, info, False, f"{n - 1} of {n} objects placed")
    last = info["targets"][-1]
    set_pose(model, data, last, basket + [*offsets[n - 1], 0.004 + catalogue.CATALOGUE[last].rest_z])
    check("grasp_multi", model, data, info, True)


def _put_balls(model, data, info, centre: np.ndarray, count: int) -> None:
    """The first ``count`` balls in the bowl (a grid on its floor, two layers), the rest 30 cm away on the table."""
    grid = [(x, y) for x in np.linspace(-0.045, 0.045, 5) for y in np.linspace(-0.045, 0.045, 5)]
    for k, name in enumerate(info["balls"]):
        if k < count:
            x, y = grid[k % len(grid)]
            position = centre + [x, y, 0.004 + catalogue.BALL_RADIUS + 0.015 * (k // len(grid))]
        else:
            position = centre + [0.3, -0.3 + 0.016 * k, catalogue.BALL_RADIUS]
        data.qpos[model.jnt_qposadr[model.body_jntadr[body_id(model, name)]] + np.arange(3)] = position


def test_pour_water_counts_the_balls_in_the_bowl():
    model, data, info = reset("pour_water")
    assert len(info["balls"]) >= 30 and info["needed"] == math.ceil(len(info["balls"]) / 2)
    bowl = np.array(info["bowl"]["pos"])
    _put_balls(model, data, info, bowl, info["needed"] - 1)
    check("pour_water", model, data, info, False, f"{info['needed'] - 1} of {len(info['balls'])} balls")
    _put_balls(model, data, info, bowl, info["needed"])
    check("pour_water", model, data, info, True)
    # balls on the rim are not in the bowl
    for name in info["balls"]:
        data.qpos[model.jnt_qposadr[model.body_jntadr[body_id(model, name)]] + np.arange(3)] = bowl + [
            catalogue.BOWL_INNER + 0.003,
            0.0,
            catalogue.BOWL_HEIGHT + catalogue.BALL_RADIUS,
        ]
    check("pour_water", model, data, info, False, "0 of")


def test_pour_water_balls_start_in_the_cup_and_pour_out_when_tipped():
    model, data, info = reset("pour_water")
    cup = data.xpos[body_id(model, "cup")]
    balls = np.array([data.xpos[body_id(model, name)] for name in info["balls"]]) - cup
    assert np.linalg.norm(balls[:, :2], axis=1).max() < catalogue.CUP_INNER and balls[:, 2].max() < catalogue.CUP_HEIGHT
    set_pose(model, data, "cup", cup + [0, 0, 0.002], euler_quat(rx=np.pi / 2))  # tipped over, hand-placed
    settle(model, data, info, "pour_water", 0.5)
    balls = np.array([data.xpos[body_id(model, name)] for name in info["balls"]]) - data.xpos[body_id(model, "cup")]
    assert np.count_nonzero(np.linalg.norm(balls, axis=1) > catalogue.CUP_HEIGHT) > len(info["balls"]) // 3


def test_push_cube_within_3_cm_counts_lifted_does_not():
    model, data, info = reset("push_cube")
    goal, rest = np.array(info["goal"]["pos"]), catalogue.CUBE.rest_z
    set_pose(model, data, "cube", goal + [0.02, 0.0, rest])
    check("push_cube", model, data, info, True)
    set_pose(model, data, "cube", goal + [0.04, 0.0, rest])
    check("push_cube", model, data, info, False, "4.0 cm from the target")
    set_pose(model, data, "cube", goal + [0.0, 0.0, rest * np.sqrt(2)], euler_quat(rx=np.pi / 4))
    check("push_cube", model, data, info, True)  # tipped onto an edge while pushed: its centre rises, not lifted
    set_pose(model, data, "cube", goal + [0.0, 0.0, rest + 0.03])
    check("push_cube", model, data, info, False, "lifted 3.0 cm")
    get_task("push_cube").update(model, data, info)  # the monitor remembers the lift
    set_pose(model, data, "cube", goal + [0.0, 0.0, rest])
    check("push_cube", model, data, info, False, "lifted")


def test_stack_bottle_upright_on_the_rack_for_1_s():
    model, data, info = reset("stack_bottle")
    rack = np.array(info["rack"]["pos"])
    set_pose(model, data, "bottle", rack + [0.0, 0.0, catalogue.RACK_TOP])
    settle(model, data, info, "stack_bottle", REST_S / 2)
    check("stack_bottle", model, data, info, False, "rested on the rack")
    settle(model, data, info, "stack_bottle", REST_S)
    check("stack_bottle", model, data, info, True)
    set_pose(model, data, "bottle", rack + [0.0, 0.0, catalogue.RACK_TOP + 0.01], euler_quat(rx=np.radians(25)))
    check("stack_bottle", model, data, info, False, "tilted 25 degrees")
    model, data, info = reset("stack_bottle")
    settle(model, data, info, "stack_bottle", 1.2)
    check("stack_bottle", model, data, info, False, "not standing on the rack")


def test_box_doll_in_the_box_counts_on_the_rim_does_not():
    model, data, info = reset("box_doll")
    box, rest = np.array(info["receptacle"]["pos"]), catalogue.DOLL.rest_z
    set_pose(model, data, "doll", box + [0.0, 0.0, 0.004 + rest], euler_quat(rz=0.4))
    check("box_doll", model, data, info, True)
    set_pose(model, data, "doll", box + [0.0, catalogue.TOY_BOX_INNER[1] + 0.003, catalogue.TOY_BOX_HEIGHT + rest])
    check("box_doll", model, data, info, False, "not in the box")


def test_press_button_beyond_80_percent():
    model, data, info = reset("press_button")
    address, travel = model.jnt_qposadr[model.joint(JOINT).id], info["button"]["travel"]
    data.qpos[address] = -0.5 * travel
    check("press_button", model, data, info, False, "pressed 50%")
    data.qpos[address] = -0.85 * travel
    check("press_button", model, data, info, True)
    get_task("press_button").update(model, data, info)  # a press that was deep enough counts after release
    settle(model, data, info, "press_button", 0.3)
    assert data.qpos[address] > -0.05 * travel  # the spring pushed it back up
    check("press_button", model, data, info, True)


def test_press_button_is_pressed_by_a_finger():
    """The spring is soft enough for a finger: the DexH13 palm pushed down onto the cap presses it fully."""
    model, data, info = reset("press_button")
    hand = HandModel(model, "dexh13", "right", HAND_PREFIX)
    native = home_native("dexh13")
    button = np.array(info["button"]["pos"])
    native[:3] = button + [-0.03, 0.0, catalogue.CAP_Z + 0.006 + 0.015 + 0.002]  # palm just above the cap
    hand.set_native(data, native)
    native[2] -= 0.02
    hand.command(data, native)
    settle(model, data, info, "press_button", 0.5)
    check("press_button", model, data, info, True)


def test_move_bottle_upright_in_the_area():
    model, data, info = reset("move_bottle")
    area = np.array(info["area"]["pos"])
    set_pose(model, data, "bottle", area + [0.02, -0.03, 0.0])
    check("move_bottle", model, data, info, True)
    set_pose(model, data, "bottle", area + [0.08, 0.0, 0.0])
    check("move_bottle", model, data, info, False, "outside the area")
    set_pose(model, data, "bottle", area + [0.0, 0.0, 0.03], euler_quat(ry=np.radians(30)))
    check("move_bottle", model, data, info, False, "tilted 30 degrees")
    set_pose(model, data, "bottle", area + [0.0, 0.0, 0.05])
    check("move_bottle", model, data, info, False, "not standing")


def test_tool_use_bar_out_of_the_slot():
    model, data, info = reset("tool_use")
    slot, bar = np.array(info["slot"]["pos"]), catalogue.BAR
    out = catalogue.TUNNEL_HALF_LENGTH + catalogue.BAR_HALF[1]  # the bar's centre this far along: just out
    set_pose(model, data, "bar", slot + [0.0, 0.05, bar.rest_z])
    check("tool_use", model, data, info, False, "short of leaving the slot")
    set_pose(model, data, "bar", slot + [0.0, -(out - 0.01), bar.rest_z])
    check("tool_use", model, data, info, False, "1.0 cm short")
    set_pose(model, data, "bar", slot + [0.0, out + 0.01, bar.rest_z])
    check("tool_use", model, data, info, True)


def test_tool_use_slot_is_narrower_than_any_finger():
    slot = 2 * catalogue.TUNNEL_INNER
    for embodiment in ("mano", "dexh13"):
        radii = [g.size[0] for link in hand_description(embodiment).links for g in link.geoms if g.type == "capsule"]
        assert 2 * min(radii) > slot, embodiment
    fingers = [sorted(g.size)[:2] for link in hand_description("gripper").links for g in link.geoms]
    assert all(second > slot for _, second in fingers)  # no gripper part fits through in both directions
    shaft = 2 * np.array(catalogue.STICK_SHAFT.size)
    assert 2 * catalogue.BAR_HALF[0] < slot and max(shaft[0], shaft[2]) < slot  # the bar and the stick's shaft do


def test_tool_use_stick_reaches_through_before_its_handle_meets_the_lead_in():
    half, lead = catalogue.TUNNEL_HALF_LENGTH, catalogue.LEAD_IN_LENGTH
    shaft, handle = catalogue.STICK_SHAFT, catalogue.STICK_HANDLE
    assert 2 * shaft.size[1] > 2 * half + lead  # tip at the far end: the handle still short of the near mouth
    assert shaft.pos[2] - shaft.size[2] == pytest.approx(handle.pos[2] - handle.size[2])  # both on the table
    mouth = 2 * (catalogue.TUNNEL_INNER + catalogue.LEAD_IN_FLARE)
    assert 2 * catalogue.TUNNEL_INNER < mouth < 2 * handle.size[0]


def test_support_is_the_weight_at_rest_and_nothing_in_the_air():
    model, data, _ = reset("tool_use")
    for _ in range(300):
        mujoco.mj_step(model, data)
    weight = model.body_subtreemass[body_id(model, "stick")] * -model.opt.gravity[2]
    assert support(model, data, "stick") == pytest.approx(weight, rel=0.05)
    set_pose(model, data, "stick", [0.1, 0.0, 0.3])
    mujoco.mj_forward(model, data)
    assert support(model, data, "stick") == 0.0


@pytest.mark.parametrize("region", range(4))
def test_tool_use_stick_points_to_the_middle(region):
    model, data, _ = reset("tool_use", region)
    mujoco.mj_forward(model, data)
    position, quat = np.split(pose(model, data, "stick"), [3])
    shaft = Rotation.from_quat(quat, scalar_first=True).as_matrix()[:, 1]
    assert shaft[1] * position[1] < 0 and abs(shaft[1]) > np.cos(np.radians(21))


def test_home_is_above_the_workspace_edge():
    assert HOME_POSITION[0] < 0 < HOME_POSITION[2]
