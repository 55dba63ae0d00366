"""TaskEnv: observations (image, JAAS state read back from the simulator), stepping at the control rate,
determinism from the trial spec, input errors, and scripted gripper episodes that complete three tasks."""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: it picks its GL backend then

import importlib.util
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_eval.env import TaskEnv
from advdex_eval.runner.execute import run_trial
from advdex_eval.runner.plan import Trial
from advdex_eval.sim import EMBODIMENTS, PANDA
from advdex_eval.sim.render import rendering_error
from advdex_eval.tasks import TrialSpec, protocol
from advdex_eval.tasks.scene import home_native


def needs_rendering():
    if rendering_error():
        pytest.skip(rendering_error())


def test_reset_and_step_render_and_advance_time():
    needs_rendering()
    with TaskEnv("push_cube", "dexh13") as env:
        obs = env.reset(protocol("push_cube", 0)[6])
        assert obs["image"].shape == (96, 96, 3) and obs["image"].dtype == np.uint8 and obs["image"].std() > 5
        assert obs["state"].shape == (108,) and obs["state"].dtype == np.float32
        assert obs["state_mask"].shape == (108,) and obs["state_mask"].dtype == bool
        assert obs["native"].shape == (19,) and obs["time"] == 0.0
        assert obs["instruction"] == "push the red cube onto the green target"
        for k in range(1, 4):
            obs = env.step(home_native("dexh13"))
            assert obs["time"] == pytest.approx(0.1 * k, abs=1e-9) and obs["image"].shape == (96, 96, 3)
        assert not env.done and env.success()[0] is False
        env.data.time = env.time_limit_s
        assert env.done


def test_image_size_and_rates_are_configurable():
    needs_rendering()
    with TaskEnv("press_button", "gripper", image_size=48, control_hz=20.0) as env:
        obs = env.step(home_native("gripper"))
        assert obs["image"].shape == (48, 48, 3) and obs["time"] == pytest.approx(0.05)
    env = TaskEnv("press_button", "gripper", render=False, physics_hz=1000.0)
    assert env.model.opt.timestep == 0.001 and env.substeps == 100
    assert env.step(home_native("gripper"))["image"] is None


def test_the_renderers_draw_what_mujocos_default_renderer_draws():
    """The env's renderers share one GL context, use the smallest font and a scene sized to the model: two
    alive at once, on two scenes (pour_water's, with the most geoms, and push_cube's), at two sizes, rendered
    in turn, each gives MuJoCo's default renderer's image, pixel for pixel."""
    needs_rendering()

    def default_image(env, size):
        renderer = mujoco.Renderer(env.model, size, size)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        renderer.update_scene(env.data, camera="main")
        image = renderer.render()
        renderer.close()
        return image

    with TaskEnv("pour_water", "mano") as pour, TaskEnv("push_cube", "dexh13", image_size=64) as push:
        for _ in range(2):
            images = [env.step(home_native(env.embodiment_name))["image"] for env in (pour, push)]
            assert pour.model.ngeom > 60 and images[0].shape == (96, 96, 3) and images[1].shape == (64, 64, 3)
            for env, image in zip((pour, push), images, strict=True):
                assert np.array_equal(image, default_image(env, env.image_size))


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_state_round_trips_the_hand_pose(embodiment):
    env = TaskEnv("grasp_single", embodiment, render=False)
    mask = env.observation()["state_mask"]
    assert mask[: jaas.HAND_DIM].any() and not mask[jaas.HAND_DIM :].any()  # the right hand only
    native = home_native(embodiment)
    native[:3] += [0.05, -0.03, -0.04]
    if embodiment == "mano":
        native[6:] = 0.1  # every finger joint a little bent
    else:
        native[6:] = np.asarray(env.embodiment.lower) + 0.3 * (np.subtract(env.embodiment.upper, env.embodiment.lower))
    env.hand.set_native(env.data, native)  # teleported: read back exactly
    mujoco.mj_forward(env.model, env.data)
    expected, _ = env.embodiment.to_jaas(np.concatenate([native, np.zeros_like(native)]), hands=("right",))
    np.testing.assert_allclose(env.observation()["state"][mask], expected[mask], atol=1e-5)
    for _ in range(5):  # commanded: reached within a few control steps
        state = env.step(native)["state"]
    np.testing.assert_allclose(state[mask][:9], expected[mask][:9], atol=5e-3)


def test_an_observations_state_is_of_its_own_moment_when_read_later():
    # the JAAS state is converted when first read: read after more steps, it is still the observed moment's
    env = TaskEnv("push_cube", "dexh13", render=False)
    first = env.reset(protocol("push_cube", 0)[0])
    native = env.hand.read_native(env.data).copy()
    native[0] += 0.02
    now = env.step(native)
    expected, mask = env.embodiment.to_jaas(np.concatenate([first["native"], np.zeros(19)]), hands=("right",))
    np.testing.assert_allclose(first["state"], expected, atol=1e-6)
    assert not np.allclose(now["state"], first["state"])
    assert list(now) == ["image", "state", "state_mask", "native", "instruction", "time"]
    assert dict(now)["state_mask"].tolist() == mask.tolist()


def test_the_hand_moves_smoothly_between_control_steps():
    # its targets ramp over each step: it is still moving at the commanded speed when the step ends (set at once,
    # the wrist reached each target within 30 ms and stood still until the next)
    env = TaskEnv("push_cube", "dexh13", render=False)
    env.reset(protocol("push_cube", 0)[0])
    native, speeds = env.hand.read_native(env.data).copy(), []
    for _ in range(12):  # 0.15 m/s along x
        native[0] += 0.015
        env.step(native)
        speeds.append(env.data.qvel[env.hand.dofs[0]])
    assert np.median(speeds[4:]) == pytest.approx(0.15, rel=0.2)
    np.testing.assert_allclose(env.data.mocap_pos[env.hand.mocap], native[:3])  # the command, at the step's end


class JumpingPolicy:
    """A bad policy: wrist targets 0.5 m to either side of where the hand is, every control step (1 m jumps)."""

    needs_image = False

    def reset(self, task, instruction):
        pass

    def act(self, observation):
        chunk = np.repeat(observation["state"][None].astype(np.float64), 8, axis=0)
        chunk[:, jaas.WRIST_T] += 0.5 * np.array([[1.0, -1.0, 0.0]]) * np.resize([1.0, -1.0], 8)[:, None]
        return chunk, observation["state_mask"]


def test_a_jumping_policy_moves_the_arm_at_its_limits_and_the_trial_counts_the_clipping():
    env = TaskEnv("push_cube", "dexh13", render=False)
    speeds = []
    record = run_trial(
        env,
        JumpingPolicy(),
        Trial(0, 0, protocol("push_cube", 0)[0]),
        replan=8,
        time_limit_s=2.0,
        watch=lambda e: speeds.append(np.linalg.norm(e.data.qvel[e.hand.dofs[:3]])),
    )
    assert record["steps"] == 20 and record["clipped_steps"] == 20 and record["clipped_by"]["wrist_speed"] == 20
    assert record["limit_ratio_max"] > 5  # 1 m asked for in 0.1 s: 10 m/s, the arm's limit 1.7
    assert max(speeds) < 1.1 * PANDA.speed


def test_reset_is_deterministic_from_the_spec():
    needs_rendering()
    with TaskEnv("grasp_single", "dexh13", variant="unseen_env") as env:
        spec = protocol("grasp_single", 1, "unseen_env")[13]
        first = env.reset(spec)
        qpos = env.data.qpos.copy()
        env.step(home_native("dexh13"))
        second = env.reset(spec)
        np.testing.assert_array_equal(env.data.qpos, qpos)
        np.testing.assert_array_equal(first["image"], second["image"])
        env.reset(protocol("grasp_single", 1, "unseen_env")[14])
        assert not np.array_equal(env.data.qpos, qpos)
        assert env.object_pose(env.info["target"]).shape == (7,)


def test_input_errors():
    with pytest.raises(InputError, match="unknown task"):
        TaskEnv("juggle")
    with pytest.raises(InputError, match="unknown embodiment"):
        TaskEnv("push_cube", "octopus")
    with pytest.raises(InputError, match="no variant"):
        TaskEnv("push_cube", variant="omnishare_unseen")
    with pytest.raises(InputError, match="whole number"):
        TaskEnv("push_cube", control_hz=30.0, render=False)
    env = TaskEnv("push_cube", render=False)
    with pytest.raises(InputError, match="not for this env"):
        env.reset(TrialSpec("pour_water", 0, 1))
    with pytest.raises(InputError, match="expected one native hand"):
        env.step(np.zeros(7))


class ScriptedGripper:
    """Drives the gripper through waypoints: the TCP position and a tilt about world x interpolated linearly
    over each segment's control steps, the jaw width set at once."""

    def __init__(self, env: TaskEnv, rotation: Rotation):
        self.env, self.rotation = env, rotation
        self.position, self.tilt = env.hand.read_native(env.data)[:3].copy(), 0.0

    def go(self, position, width: float, steps: int, tilt: float = 0.0) -> None:
        start, tilt0 = self.position, self.tilt
        for i in range(1, steps + 1):
            f = i / steps
            rotation = Rotation.from_rotvec([tilt0 + (tilt - tilt0) * f, 0.0, 0.0]) * self.rotation
            self.env.step(np.concatenate([start + (np.asarray(position) - start) * f, rotation.as_rotvec(), [width]]))
        self.position, self.tilt = np.asarray(position, float), tilt


DOWN = Rotation.from_rotvec([0.0, np.pi, 0.0])  # the gripper's approach axis pointing down


def test_a_scripted_gripper_places_the_object_into_the_box():
    """The tasks can be done: pick and place, top-down (7.3 s of the 20 s)."""
    env = TaskEnv("grasp_single", "gripper", render=False)
    env.reset(protocol("grasp_single", 0)[6])  # the yellow ball: round, 7 of the jaw's 8 cm
    target, box = env.object_pose(env.info["target"])[:3], np.array(env.info["receptacle"]["pos"])
    gripper = ScriptedGripper(env, DOWN)
    for position, width, steps in [
        (target + [0, 0, 0.15], 0.08, 10),
        (target, 0.08, 10),
        (target, 0.0, 8),
        (target + [0, 0, 0.15], 0.0, 10),
        (box + [0, 0, 0.15], 0.0, 15),
        (box + [0, 0, 0.055], 0.0, 8),
    ]:
        gripper.go(position, width, steps)
    assert env.success() == (False, f"the {env.info['object']} is in the box but still held")
    gripper.go(box + [0, 0, 0.055], 0.08, 5)
    gripper.go(box + [0, 0, 0.20], 0.08, 10)
    assert env.success() == (True, None)


def test_a_scripted_gripper_pours_the_water():
    env = TaskEnv("pour_water", "gripper", render=False)
    env.reset(protocol("pour_water", 0)[0])
    cup, bowl = env.object_pose("cup")[:3], np.array(env.info["bowl"]["pos"])
    side = 1.0 if cup[1] > bowl[1] else -1.0
    over = bowl + [0.0, side * 0.04, 0.18]
    gripper = ScriptedGripper(env, DOWN)
    for position, width, steps in [(cup + [0, 0, 0.2], 0.08, 10), (cup + [0, 0, 0.07], 0.08, 10)]:
        gripper.go(position, width, steps)
    gripper.go(cup + [0, 0, 0.07], 0.0, 8)
    gripper.go(cup + [0, 0, 0.25], 0.0, 10)
    gripper.go(over, 0.0, 20)
    assert env.task.balls_in_bowl(env.model, env.data, env.info) == 0
    gripper.go(over, 0.0, 20, tilt=side * 2.2)  # the cup's opening turns toward the bowl
    # held there 1 s while the balls still flow out: ended as the tilt did, the first 8 trials of the protocol
    # poured 15-18 of 30 (15 needed), and 13-22 with the arm's and jaw's speed limits; held, 23-29
    gripper.go(over, 0.0, 10, tilt=side * 2.2)
    assert env.success() == (True, None)


def test_a_scripted_gripper_stacks_the_bottle_for_1_s():
    env = TaskEnv("stack_bottle", "gripper", render=False)
    env.reset(protocol("stack_bottle", 0)[0])
    bottle, rack = env.object_pose("bottle")[:3], np.array(env.info["rack"]["pos"])
    above_rack = rack + [0.0, 0.0, env.info["rack"]["top"] + 0.082]  # the grasp height over the rack's top
    gripper = ScriptedGripper(env, Rotation.from_rotvec(home_native("gripper")[3:6]))  # side grasp, as at home
    for position, width, steps in [
        (bottle + [-0.15, 0, 0.08], 0.08, 10),
        (bottle + [0, 0, 0.08], 0.08, 10),
        (bottle + [0, 0, 0.08], 0.0, 8),
        (bottle + [0, 0, 0.2], 0.0, 10),
        (rack + [0, 0, 0.2], 0.0, 20),
        (above_rack, 0.0, 10),
        (above_rack, 0.08, 5),
        (above_rack - [0.15, 0, 0], 0.08, 5),
    ]:
        gripper.go(position, width, steps)
    ok, why = env.success()
    assert not ok and "rested on the rack" in why
    gripper.go(above_rack - [0.15, 0, 0], 0.08, 6)
    assert env.success() == (True, None)


@pytest.mark.skipif(importlib.util.find_spec("triton") is None, reason="triton is not installed")
def test_torch_can_load_triton_after_the_env_rendered():
    """llvmpipe and triton each carry an LLVM: triton imported after a render used to kill the process (a
    transformers text encoder loaded after an env rendered, as a notebook or a test run does)."""
    if rendering_error():
        pytest.skip(rendering_error())
    script = "from advdex_eval.env import TaskEnv; TaskEnv('push_cube').render(); import triton; print('alive')"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert (done.returncode, done.stdout.strip()) == (0, "alive"), done.stderr[-2000:]
