"""Contact blow-ups (docs/sim-models.md, "Wrist force"; docs/advdex-eval.md, "Implausible speed"): the DexH13
pushing its wrist target 6 cm below where it meets a can, its fingers closing (what a failed learned grasp
does), no longer crushes it (before the arm's force limit this test saw 4.4 kN on the can; pushed on longer,
bench/diag_contact.py's scenario threw it 5 m at 10.6 m/s); and an object thrown faster than falling and the arm
explain is flagged in trials.jsonl, one thrown slower is not.

ThrowPolicy is imported by the spawned worker by name, so the repository root goes on sys.path."""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from tests.conftest import invoke

from advdex_eval.cli import main
from advdex_eval.env import TaskEnv
from advdex_eval.object_speed import IMPLAUSIBLE_SPEED
from advdex_eval.runner.execute import run_trial
from advdex_eval.runner.plan import Trial
from advdex_eval.runner.registry import POLICIES, PolicyContext, PolicyEntry
from advdex_eval.tasks import protocol
from advdex_eval.tasks.scene import home_native

ROOT = Path(__file__).resolve().parents[2]


def hand_touches(env, body: int) -> bool:
    """Whether a geom of the hand touches ``body``."""
    m, d = env.model, env.data
    hand = m.body_rootid[env.hand.root]
    for i in range(d.ncon):
        bodies = m.geom_bodyid[d.contact.geom[i]]
        if body in bodies and hand in m.body_rootid[bodies]:
            return True
    return False


def test_a_wrist_pushed_below_a_can_does_not_crush_it_nor_throw_it():
    env = TaskEnv("grasp_single", embodiment="dexh13", render=False)
    spec = next(s for s in protocol("grasp_single", 0) if env.reset(s) and env.info["target"] == "blue_can")
    env.reset(spec)
    can = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, "blue_can")
    start = env.data.xpos[can].copy()
    native = home_native("dexh13")
    above = np.array([start[0] - 0.02, start[1], native[2]])
    for k in range(1, 16):  # over the can in 1.5 s
        native[:3] = native[:3] + (above - native[:3]) / (16 - k)
        env.step(native)
    while not hand_touches(env, can):  # down at 5 cm/s until the hand meets it
        native[2] -= 0.005
        env.step(native)
        assert native[2] > 0, "the hand never met the can"
    native[2] -= 0.06  # the target 6 cm below: the arm pushes down
    closed = env.model.actuator_ctrlrange[env.hand.ctrl, 1]
    force, wrench = 0.0, np.zeros(6)
    for k in range(20):  # pushing, and the fingers closing over the can, for 2 s
        native[6:] = native[6:] + (closed - native[6:]) * (k / 20)
        env.step(native)
        for i in range(env.data.ncon):
            if can in env.model.geom_bodyid[env.data.contact.geom[i]]:
                mujoco.mj_contactForce(env.model, env.data, i, wrench)
                force = max(force, wrench[0])
    fields = env.object_speed.fields()
    assert fields["object_speed_max"] < 1.0 and not fields["implausible_speed"], fields  # before: 10.6 m/s
    assert force < 400.0  # before: 4.4 kN
    assert np.linalg.norm(env.data.xpos[can][:2] - start[:2]) < 0.05 and env.data.xpos[can][2] > 0  # on the table


class ThrowPolicy:
    """Holds still, and at its first step throws the task's target at ``argument`` m/s along +x: no hand does that."""

    needs_image = False

    def __init__(self, context, argument=None):
        self.speed = float(argument)

    def bind_env(self, env) -> None:
        self.env = env

    def reset(self, task: str, instruction: str) -> None:
        body = mujoco.mj_name2id(self.env.model, mujoco.mjtObj.mjOBJ_BODY, self.env.info["target"])
        dof = self.env.model.jnt_dofadr[self.env.model.body_jntadr[body]]
        self.env.data.qvel[dof : dof + 3] = (self.speed, 0.0, 0.0)

    def act(self, observation):
        state = np.asarray(observation["state"], np.float32)
        return np.repeat(state[None], 4, axis=0), np.asarray(observation["state_mask"], bool)


@pytest.fixture
def throw_registered(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the spawned worker imports the policy by name
    target = "tests.advdex_eval.test_object_speed:ThrowPolicy"
    monkeypatch.setitem(POLICIES, "throw", PolicyEntry(target, "SPEED", "throws the target (tests)"))


def test_a_throw_slower_than_the_threshold_is_not_flagged():
    env = TaskEnv("grasp_single", embodiment="dexh13", render=False)
    policy = ThrowPolicy(PolicyContext("dexh13", ("grasp_single",), 10.0, 0), "1.5")
    record = run_trial(env, policy, Trial(0, 0, protocol("grasp_single", 0)[0]), replan=4, time_limit_s=0.5)
    assert 0.5 < record["object_speed_max"] < IMPLAUSIBLE_SPEED and record["implausible_speed"] is False, record


def test_a_throw_faster_than_the_threshold_is_flagged_in_trials_jsonl(tmp_path, throw_registered):
    out = tmp_path / "eval"
    args = ["--tasks", "grasp_single", "--trials", "1", "--time-limit", "0.5", "--image-size", "16", "--quiet"]
    code, _, err = invoke(main, "trials", "--policy", "throw:4", *args, "--out", str(out))
    assert code == 0, err
    (record,) = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert record["implausible_speed"] is True and record["object_speed_max"] > IMPLAUSIBLE_SPEED, record
    assert record["object_speed_body"] == protocol_target(record)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks"]["grasp_single"]["n_implausible_speed"] == summary["overall"]["n_implausible_speed"] == 1


def protocol_target(record: dict) -> str:
    env = TaskEnv(record["task"], embodiment="dexh13", render=False)
    env.reset(protocol(record["task"], 0)[record["trial"]])
    return env.info["target"]
