"""The grasp margin (advdex_eval.sim.grasp_margin): closing directions from each hand's model, targets moved only
for fingers touching an object and only toward closing, within the actuators' ranges; no margin, or no contact, is
the unmodified execution; the recorded command stays the command; the CLI records the margin in the settings."""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json

import mujoco
import numpy as np
import pytest
from tests.conftest import invoke

from advdex_common import jaas
from advdex_common.embodiments.base import wrist_to_jaas
from advdex_common.errors import InputError
from advdex_eval.cli import main
from advdex_eval.env import TaskEnv
from advdex_eval.sim import HandModel, hand_spec
from advdex_eval.sim.grasp_margin import GraspMargin, closing_directions, finger_of_bodies, jaas_gains
from advdex_eval.tasks import protocol
from advdex_eval.tasks.scene import home_native

FLEXING = {  # the controls with a closing direction, and the direction
    "dexh13": {
        **{f"{f}_{k}": 1 for f in ("index", "middle", "ring") for k in (1, 2)},
        **{f"thumb_{k}": 1 for k in (1, 2, 3)},
    },
    "mano": {
        **{f"{f}_{j}_z": 1 for f in ("index", "middle", "ring", "pinky") for j in ("mcp", "pip", "dip")},
        "thumb_cmc_z": 1,
        "thumb_mcp_y": -1,
        "thumb_mcp_z": 1,
        "thumb_ip_y": -1,
        "thumb_ip_z": 1,
    },
    "gripper": {"width": -1},
}


def bare_hand(embodiment: str):
    """A hand alone with its canonical wrist frame at the world origin, in its open pose (the flat JAAS hand)."""
    model = hand_spec(embodiment).compile()
    hand, data = HandModel(model, embodiment), mujoco.MjData(model)
    flat = np.zeros(jaas.JAAS_DIM)
    flat[jaas.WRIST] = wrist_to_jaas(np.eye(3), np.zeros(3))
    native = hand.embodiment.from_jaas(flat, jaas.mask_of("right"))[0][: hand.embodiment.native_dim]
    hand.set_native(data, native)
    return model, hand, data


def pose(model, hand, data, q) -> None:
    data.qpos[hand.qpos] = q
    data.qpos[hand.passive_qpos] = hand.passive_ratio * q[hand.passive_driver] + hand.passive_offset
    mujoco.mj_kinematics(model, data)


@pytest.mark.parametrize("embodiment", FLEXING)
def test_closing_directions_come_from_the_model_and_close_the_hand(embodiment):
    """The flexion controls and their directions, read from the ranges and the open pose; each, moved that way
    from the open pose, brings its finger's tip toward a point 5 cm in front of the palm (the gripper's pads
    toward each other)."""
    model, hand, data = bare_hand(embodiment)
    closing = closing_directions(model, hand)
    names = [model.actuator(c).name for c in hand.ctrl]
    assert {n: int(s) for n, s in zip(names, closing, strict=True) if s} == FLEXING[embodiment]
    finger = finger_of_bodies(model, hand)
    rest = data.qpos[hand.qpos].copy()
    pose(model, hand, data, rest)
    palm = [g for g in range(model.ngeom) if model.geom_bodyid[g] == hand.root and model.geom_contype[g]]
    in_front = data.geom_xpos[palm[0]] + 0.05 * np.array([0.0, -1.0, 0.0])  # the palm faces canonical -Y
    for k in np.flatnonzero(closing):
        tips = [
            s
            for s in range(model.nsite)
            if finger[model.site_bodyid[s]] == finger[model.jnt_bodyid[model.actuator_trnid[hand.ctrl[k], 0]]]
        ]
        pose(model, hand, data, rest)
        before = data.site_xpos[tips].copy()
        moved = rest.copy()
        moved[k] += closing[k] * 0.002
        pose(model, hand, data, moved)
        after = data.site_xpos[tips]
        if embodiment == "gripper":
            assert np.linalg.norm(after[0] - after[1]) < np.linalg.norm(before[0] - before[1])
        else:
            assert (after - before).mean(0) @ (in_front - before.mean(0)) > 0, names[k]


def test_the_margin_is_in_jaas_radians():
    for embodiment, gain in (("mano", 1.0), ("dexh13", 1.0), ("gripper", 12.5)):
        _, hand, _ = bare_hand(embodiment)
        np.testing.assert_allclose(jaas_gains(hand), gain)


def touching_env(margin: float = 0.3) -> TaskEnv:
    """grasp_single on the DexH13 with the red block moved onto the index fingertip."""
    env = TaskEnv("grasp_single", "dexh13", render=False, grasp_margin=margin)
    env.reset(protocol("grasp_single", 0)[0])
    model, data = env.model, env.data
    block = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, env.info["target"])
    address = model.jnt_qposadr[model.body_jntadr[block]]
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "right/index_tip")
    data.qpos[address : address + 3] = data.site_xpos[tip]
    mujoco.mj_forward(model, data)
    return env


def test_only_touching_fingers_close_and_only_toward_closing_within_the_ranges():
    env = touching_env(0.3)
    margin = env.margin
    touching = margin.touching(env.data)
    index = margin.control_finger[0]  # index_0 is the first control
    assert touching[index] and not touching.all()
    rng = np.random.default_rng(0)
    for _ in range(20):
        controls = rng.uniform(margin.lower, margin.upper)
        out = margin(env.data, controls)
        moved = out != controls
        closes = touching[margin.control_finger] & (margin.closing != 0)
        assert not (moved & ~closes).any()  # abduction joints and free fingers are left as commanded
        assert (np.sign(out - controls)[moved] == margin.closing[moved]).all()
        assert ((out >= margin.lower) & (out <= margin.upper)).all()
        room = np.where(margin.closing > 0, margin.upper - controls, controls - margin.lower)
        full = closes & (room >= 0.3)
        np.testing.assert_allclose(np.abs(out - controls)[full], 0.3)
    past = margin.upper + 0.1  # a command past the range is not pulled back by the margin
    np.testing.assert_array_equal(margin(env.data, past)[margin.closing > 0], past[margin.closing > 0])


def test_the_table_and_the_hand_itself_are_not_objects():
    env = TaskEnv("grasp_single", "dexh13", render=False, grasp_margin=0.2)
    model, objects = env.model, env.margin.geom_object
    table = model.geom_bodyid == 0
    hand = model.body_rootid[model.geom_bodyid] == env.hand.root
    block = model.geom_bodyid == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, env.info["target"])
    assert table.any() and not objects[table].any() and not objects[hand].any() and objects[block].all()


def test_the_command_is_recorded_unchanged_while_the_finger_targets_close():
    env = touching_env(0.3)
    native = home_native("dexh13")
    commanded = native[6:]  # the DexH13's controls are its native joints
    expected = env.margin(env.data, commanded)
    assert (expected != commanded).any()
    env.step(native)
    np.testing.assert_array_equal(env.command, native)
    np.testing.assert_array_equal(env.data.ctrl[env.hand.ctrl], expected)


def test_no_margin_or_no_contact_executes_the_command_bit_for_bit():
    spec = protocol("grasp_single", 0)[0]
    plain, zero, margin = (TaskEnv("grasp_single", "dexh13", render=False, grasp_margin=m) for m in (0.0, 0.0, 0.3))
    assert plain.margin is None and zero.margin is None and isinstance(margin.margin, GraspMargin)
    native = home_native("dexh13")
    native[8] += 0.5  # index_2 flexes in the air: nothing touches
    for env in (plain, margin):
        env.reset(spec)
        for _ in range(3):
            env.step(native)
    assert not margin.margin.touching(margin.data).any()
    np.testing.assert_array_equal(plain.data.qpos, margin.data.qpos)
    np.testing.assert_array_equal(plain.data.ctrl, margin.data.ctrl)


def test_a_bad_margin_is_an_input_error():
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(InputError, match="grasp margin"):
            TaskEnv("press_button", "gripper", render=False, grasp_margin=bad)


def test_trials_records_the_margin_in_its_settings(tmp_path):
    code, out, err = invoke(
        main,
        "trials",
        "--policy",
        "random",
        "--tasks",
        "press_button",
        "--embodiment",
        "mano",
        "--trials",
        "1",
        "--image-size",
        "16",
        "--time-limit",
        "0.3",
        "--grasp-margin",
        "0.25",
        "--out",
        tmp_path / "r",
        "--json",
        "--quiet",
    )
    assert code == 0, err
    assert json.loads(out)["settings"]["grasp_margin"] == 0.25
