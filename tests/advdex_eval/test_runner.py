"""The trial runner on a fake environment (a point that must reach a seeded goal): Wilson intervals, plans and
shards, one trial's loop, the built-in policies, workers that crash, hang or raise, reproducibility, merged
shards = the unsharded run, atomic results under kill and Ctrl-C, videos.

The fakes below are imported by the spawned workers by name (``tests.advdex_eval.test_runner:...``), so the
repository root goes on sys.path (``importable``); they use no torch, so workers start fast."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from advdex_common import jaas, threads
from advdex_common.embodiments import ClipReport
from advdex_common.errors import InputError
from advdex_eval.object_speed import IMPLAUSIBLE_SPEED
from advdex_eval.runner.execute import checked_action, run_trial
from advdex_eval.runner.perturb import Perturbation
from advdex_eval.runner.plan import Trial, build_plan, parse_shard, select_tasks, shard
from advdex_eval.runner.registry import PolicyContext, PolicySpec, resolve_policy
from advdex_eval.runner.results import markdown_table, merge, read_results, wilson
from advdex_eval.runner.run import evaluate
from advdex_eval.runner.workers import WorkerConfig, run_pool, worker_threads

ROOT = Path(__file__).resolve().parents[2]
HERE = "tests.advdex_eval.test_runner"
TASKS = ["reach_a", "reach_b"]


# --- fakes ------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FakeSpec:
    task: str
    region: int
    seed: int
    variant: str = "default"


def fake_protocol(task: str, seed: int = 0) -> list[FakeSpec]:
    return [FakeSpec(task, r, 1000 * seed + 10 * r + c) for r in range(4) for c in range(5)]


class FakeEmbodiment:
    """Native hand = the wrist position (3)."""

    native_dim = 3

    def to_jaas(self, native):
        out, mask = np.zeros(jaas.JAAS_DIM, np.float32), np.zeros(jaas.JAAS_DIM, bool)
        out[:3], mask[:3] = native, True
        return out, mask

    def from_jaas(self, vector, mask=None):
        vector = np.where(mask, vector, 0.0) if mask is not None else vector
        return np.concatenate([vector[..., 0:3], vector[..., 54:57]], -1).astype(np.float32), ClipReport.none()


class PointClipping(NamedTuple):
    """The fake's Clipping (sim.limits): its step's speed over POINT_SPEED (reported only: nothing is clipped)."""

    speed: float

    @property
    def clipped(self) -> bool:
        return self.speed > 1.0


POINT_SPEED = 0.5  # m/s


class PointSpeed:
    """The fake's object_speed (advdex_eval.object_speed): the point's fastest step."""

    def __init__(self):
        self.top = 0.0

    def fields(self) -> dict:
        return {
            "object_speed_max": round(self.top, 3),
            "object_speed_body": "point",
            "implausible_speed": self.top > IMPLAUSIBLE_SPEED,
        }


class FakeEnv:
    """A point at the origin that must come within 2 cm of a goal drawn from the trial's seed, in 1 s."""

    def __init__(
        self,
        task,
        embodiment="dexh13",
        variant="default",
        image_size=96,
        control_hz=10,
        physics_hz=500,
        render=True,
        grasp_margin=0.0,
        mapping=None,
    ):
        self.task, self.size, self.dt, self.render = task, image_size, 1.0 / control_hz, render
        self.embodiment, self.time_limit_s = FakeEmbodiment(), 1.0

    def reset(self, spec):
        self.spec, self.t, self.pos, self.object_speed = spec, 0.0, np.zeros(3), PointSpeed()
        offset = 0.0 if self.task == "reach_a" else 0.05
        self.info = {"goal": np.random.default_rng(spec.seed).uniform(-0.1, 0.1, 3) + offset}
        return self.observation()

    def step(self, native, label=None):
        assert native.shape == (3,)
        self.command = np.asarray(native if label is None else label, float)
        self.clipping = PointClipping(float(np.linalg.norm(native - self.pos)) / self.dt / POINT_SPEED)
        self.object_speed.top = max(self.object_speed.top, self.clipping.speed * POINT_SPEED)
        self.pos, self.t = np.asarray(native, float), self.t + self.dt
        return self.observation()

    def observation(self):
        state, mask = self.embodiment.to_jaas(self.pos)
        image = np.full((self.size, self.size, 3), int(self.t * 100) % 256, np.uint8) if self.render else None
        return {
            "image": image,
            "state": state,
            "state_mask": mask,
            "native": self.pos,
            "instruction": "reach",
            "time": self.t,
        }

    def success(self):
        d = float(np.linalg.norm(self.pos - self.info["goal"]))
        return (True, None) if d < 0.02 else (False, f"{100 * d:.1f} cm from the goal")

    @property
    def done(self):
        return self.t >= self.time_limit_s - 1e-9

    def close(self):
        pass


class GoalPolicy:
    """Heads for the (privileged) goal in 4 steps, with noise from the trial's seed: some trials succeed."""

    needs_image = False
    horizon = 4

    def __init__(self, context, argument=None):
        self.noise = float(argument or 0.02)
        self.rng = np.random.default_rng(0)

    def reseed(self, seed):
        self.rng = np.random.default_rng(seed)

    def bind_env(self, env):
        self.goal, self.region = env.info["goal"], env.spec.region

    def reset(self, task, instruction):
        self.acts = 0

    def act(self, observation):
        self.acts += 1
        here = observation["state"][:3]
        chunk = np.zeros((self.horizon, jaas.JAAS_DIM), np.float32)
        for k in range(self.horizon):
            chunk[k, :3] = here + (self.goal - here) * (k + 1) / self.horizon + self.rng.normal(0, self.noise, 3)
        return chunk, observation["state_mask"]


class FaultyPolicy(GoalPolicy):
    """Region 1 kills its worker, region 2 hangs, region 3 raises."""

    def act(self, observation):
        if self.region == 1:
            os._exit(3)
        if self.region == 2:
            time.sleep(3600)
        if self.region == 3:
            raise RuntimeError("boom")
        return super().act(observation)


class SlowPolicy(GoalPolicy):
    def act(self, observation):
        time.sleep(0.05)
        return super().act(observation)


def bad_policy(context, argument):
    raise InputError(f"{argument}: checkpoint does not load")


# --- helpers ----------------------------------------------------------------------------------------------------


@pytest.fixture
def importable(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))


def config(policy="GoalPolicy", argument=None, **kw) -> WorkerConfig:
    spec = PolicySpec(policy, f"{HERE}:{policy}", argument)
    return WorkerConfig(spec, PolicyContext("dexh13", tuple(TASKS), 10.0, 0), env_target=f"{HERE}:FakeEnv", **kw)


def plan(per_task=5, seed=0) -> list[Trial]:
    return build_plan(TASKS, per_task, lambda t: fake_protocol(t, seed))


RUN = {
    "policy": "GoalPolicy",
    "seed": 0,
    "embodiment": "dexh13",
    "variant": "default",
    "trials_per_task": 5,
    "settings": {"control_hz": 10, "replan": 2},
}


def without(record: dict, *keys) -> dict:
    return {k: v for k, v in record.items() if k not in keys}


# --- statistics, plans ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("k", "n", "expected"),
    [
        (0, 20, (0.0, 0.16113)),
        (1, 20, (0.00888, 0.23613)),
        (10, 20, (0.29930, 0.70070)),
        (5, 10, (0.23659, 0.76341)),
        (20, 20, (0.83887, 1.0)),
        (81, 263, (0.25529, 0.36621)),
    ],
)
def test_wilson_interval_matches_known_values(k, n, expected):
    from scipy.stats import binomtest

    assert wilson(k, n) == pytest.approx(list(expected), abs=5e-6)
    assert wilson(k, n) == pytest.approx(list(binomtest(k, n).proportion_ci(method="wilson")), abs=1e-6)
    assert wilson(0, 0) is None


def test_plan_takes_the_first_n_and_shards_partition_it():
    full = plan(per_task=None)
    assert len(full) == 40 and [t.index for t in full] == list(range(40))
    first = plan(per_task=3)
    assert [(t.spec.task, t.number) for t in first] == [(task, k) for task in TASKS for k in range(3)]
    assert first[:3] == full[:3]
    shards = [shard(full, i, 3) for i in range(3)]
    assert sorted(t.index for s in shards for t in s) == list(range(40))
    assert [t.index for t in shards[1]][:3] == [1, 4, 7]
    assert parse_shard("2/4") == (2, 4) and parse_shard(None) == (0, 1)
    for bad in ("4/4", "1", "a/b", "-1/2"):
        with pytest.raises(InputError, match="--shard"):
            parse_shard(bad)
    with pytest.raises(InputError, match=r"--trials must be in 1\.\.20"):
        plan(per_task=21)


def test_task_selection_by_names_and_groups_and_errors():
    groups = {"seen": ["reach_a"], "all": TASKS}
    assert select_tasks("all", TASKS, groups) == TASKS
    assert select_tasks("reach_b,seen,reach_b", TASKS, groups) == ["reach_b", "reach_a"]
    with pytest.raises(InputError, match="unknown task 'nope'.*reach_a, reach_b.*seen, all"):
        select_tasks("reach_a,nope", TASKS, groups)


def test_policy_names_resolve_or_list_the_valid_ones(tmp_path):
    assert resolve_policy("random").target.endswith(":RandomPolicy")
    replay = resolve_policy("replay:demos.zarr")
    assert replay.argument == "demos.zarr" and replay.label == "replay:demos.zarr"
    assert resolve_policy(str(tmp_path)).target.endswith(":checkpoint_policy")
    with pytest.raises(InputError, match="unknown policy .nope.*hold, random, replay:STORE, scripted, a checkpoint"):
        resolve_policy("nope")
    for bad in ("replay", "replay:", "random:x"):
        with pytest.raises(InputError, match="expected"):
            resolve_policy(bad)


def test_trial_and_demonstration_workers_take_their_share_of_the_cores(monkeypatch):
    monkeypatch.setattr(threads, "usable_cores", lambda: 8)
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    assert [worker_threads(w) for w in (1, 2, 3, 16)] == [8, 4, 2, 1]
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # the user's (or scheduler's) figure per process
    assert worker_threads(1) == 1


# --- one trial --------------------------------------------------------------------------------------------------


def test_a_trial_replans_every_k_steps_and_stops_at_success_or_the_limit():
    env, policy = FakeEnv("reach_a"), GoalPolicy(None, "0")
    record = run_trial(env, policy, plan()[0], replan=4)
    assert record["status"] == "success" and record["steps"] == 4 and policy.acts == 1  # noise-free: 4 steps
    assert record["time"] == pytest.approx(0.4) and record["reason"] is None
    assert (record["clipped_steps"], record["clipped_by"]) == (0, {}) and 0 < record["limit_ratio_max"] < 1
    frames, policy = [], GoalPolicy(None, "0.5")
    record = run_trial(env, policy, plan()[1], replan=3, watch=lambda e: frames.append(e.t))
    assert record["status"] == "failure" and record["steps"] == 10 and record["time"] == pytest.approx(1.0)
    assert record["reason"].endswith("cm from the goal") and policy.acts == 4
    assert 0 < record["clipped_steps"] == record["clipped_by"]["speed"] <= 10 and record["limit_ratio_max"] > 1
    assert frames == pytest.approx(np.arange(11) / 10)  # watched after the reset and every control step
    record = run_trial(env, GoalPolicy(None, "0.5"), plan()[1], replan=3, time_limit_s=0.25)
    assert record["steps"] == 3 and record["time"] == pytest.approx(0.3)  # the limit is checked per control step


def test_a_perturbed_trial_executes_offset_commands_and_keeps_the_policy_s_own_as_the_command():
    env, executed, commands = FakeEnv("reach_a"), [], []
    watch = lambda e: (executed.append(e.pos.copy()), commands.append(getattr(e, "command", None)))  # noqa: E731
    run_trial(env, GoalPolicy(None, "0"), plan()[0], replan=4, watch=watch, perturb=Perturbation(1.0))
    clean = np.stack(commands[1:])  # the watcher also sees the reset, before any command
    offsets = np.stack(executed[1:]) - clean
    assert np.allclose(clean[-1], env.info["goal"])  # the policy's own commands: it heads for the goal
    assert 0.001 < np.abs(offsets).max() < 0.05  # the hand went elsewhere, by about the wrist's 1 cm
    again = []
    run_trial(
        env,
        GoalPolicy(None, "0"),
        plan()[0],
        replan=4,
        perturb=Perturbation(1.0),
        watch=lambda e: again.append(e.pos.copy()),
    )
    assert np.array_equal(np.stack(again[1:]), np.stack(executed[1:]))  # seeded by the trial


def test_bad_chunks_are_named():
    mask = np.zeros(108, bool)
    mask[:3] = True
    with pytest.raises(ValueError, match=r"shape \(108,\), expected \(H, 108\)"):
        checked_action((np.zeros(108), mask))
    with pytest.raises(ValueError, match="NaN"):
        checked_action((np.full((2, 108), np.nan), mask))
    with pytest.raises(ValueError, match="no active slot of the right hand"):
        checked_action((np.zeros((2, 108)), np.zeros(108, bool)))
    chunk, full = checked_action((np.zeros((2, 108)), mask))
    assert full.shape == (2, 108)


# --- built-in policies ------------------------------------------------------------------------------------------


def test_random_policy_is_seeded_and_stays_in_the_mask():
    from advdex_common.embodiments import get_embodiment
    from advdex_common.rotations import r6d_to_matrix
    from advdex_eval.runner.policies import RandomPolicy

    dexh13 = get_embodiment("dexh13")
    state, mask = dexh13.to_jaas(np.concatenate([[0.1, 0, 0.2, 0, 0, 0], np.full(13, 0.2), np.zeros(19)]), ("right",))
    obs = {"state": state, "state_mask": mask, "image": None, "instruction": "x", "time": 0.0}
    policy = RandomPolicy(PolicyContext("dexh13", ("t",), 10.0, 0))
    chunks = []
    for _ in range(2):
        policy.reseed(7)
        policy.reset("t", "x")
        chunks.append(policy.act(obs))
    np.testing.assert_array_equal(chunks[0][0], chunks[1][0])
    chunk, out_mask = chunks[0]
    assert chunk.shape == (16, 108) and (out_mask == mask).all() and not chunk[:, ~mask].any()
    rotations = r6d_to_matrix(chunk[:, 3:9])
    np.testing.assert_allclose(
        rotations @ rotations.transpose(0, 2, 1), np.broadcast_to(np.eye(3), (16, 3, 3)), atol=1e-5
    )
    native, _ = dexh13.from_jaas(chunk, out_mask)
    assert native.shape == (16, 38) and np.isfinite(native).all()


def test_replay_plays_the_task_s_episode_back_in_time(tmp_path):
    from advdex_common.store import Episode, write_store
    from advdex_eval.runner.policies import ReplayPolicy

    frames = 30
    episodes = []
    for k, task in enumerate(["reach_a", "reach_b"]):
        data = np.zeros((frames, 108), np.float32)
        data[:, 0] = np.arange(frames) + 100 * k
        mask = np.zeros((frames, 108), bool)
        mask[:, :9] = True
        episodes.append(
            Episode(jaas=data, jaas_mask=mask, native=data[:, :19], domain="dexh13", task=task, instruction="reach")
        )
    url = write_store(str(tmp_path / "demos.zarr"), episodes, embodiment="dexh13", fps=20.0)
    policy = ReplayPolicy(PolicyContext("dexh13", ("reach_b",), 10.0, 0), url)
    policy.reset("reach_b", "reach")
    chunk, mask = policy.act({"time": 0.5})
    # t = 0.5 s at 20 fps = frame 10; control steps of 0.1 s = 2 frames; the last frame (29) held
    assert chunk[:, 0].tolist() == [112, 114, 116, 118, 120, 122, 124, 126, 128] + [129] * 7
    assert mask.shape == (16, 108) and mask[:, :9].all()
    with pytest.raises(InputError, match="no episode of task reach_c to replay; the store has reach_a, reach_b"):
        ReplayPolicy(PolicyContext("dexh13", ("reach_a", "reach_c"), 10.0, 0), url)


def test_replay_gives_the_recorded_commands_of_the_trial_s_own_episode(tmp_path):
    from advdex_common.store import Episode, write_store
    from advdex_common.store.origin import SimOrigin
    from advdex_eval.runner.policies import ReplayPolicy
    from advdex_eval.tasks import TrialSpec

    episodes = []
    for k in range(2):
        data = np.zeros((30, 108), np.float32)
        data[:, 0] = np.arange(30) + 100 * k
        mask = np.zeros((30, 108), bool)
        mask[:, :9] = True
        origin = str(SimOrigin("reach", "default", k, 7 + k))
        episodes.append(
            Episode(
                jaas=data,
                jaas_mask=mask,
                native=data[:, :19],
                domain="dexh13",
                task="reach",
                instruction="reach",
                action=data + 0.5,
                action_mask=mask,
                origin=origin,
            )
        )
    url = write_store(str(tmp_path / "demos.zarr"), episodes, embodiment="dexh13", fps=10.0)
    policy = ReplayPolicy(PolicyContext("dexh13", ("reach",), 10.0, 0), url)
    policy.bind_env(type("Env", (), {"spec": TrialSpec("reach", 1, 8, "default")})())
    policy.reset("reach", "reach")
    chunk, _ = policy.act({"time": 2.0})  # frame 20 of episode 1: its commands from frame 20 on
    assert chunk[:, 0].tolist() == [120.5 + k for k in range(9)] + [129.5] * 7


# --- workers, faults, reproducibility, shards -------------------------------------------------------------------


def test_a_crashing_hanging_or_raising_trial_is_an_error_and_the_run_goes_on(importable):
    trials = [t for t in plan(per_task=None) if t.spec.task == "reach_a" and t.number % 5 == 0]  # regions 0..3
    start = time.monotonic()
    records = sorted(run_pool(trials, config("FaultyPolicy"), workers=2, timeout_s=2.0), key=lambda r: r["index"])
    assert time.monotonic() - start < 30
    assert [r["region"] for r in records] == [0, 1, 2, 3]
    assert records[0]["status"] in ("success", "failure")
    assert [r["status"] for r in records[1:]] == ["error"] * 3
    assert records[1]["reason"] == "the worker crashed (exit code 3)"
    assert records[2]["reason"] == "timed out after 2 s; the worker was killed"
    assert records[3]["reason"] == "RuntimeError: boom"


def test_a_policy_that_does_not_load_is_one_input_error(importable):
    with pytest.raises(InputError, match="^ckpt: checkpoint does not load$"):
        list(run_pool(plan(per_task=1), config("bad_policy", "ckpt"), workers=2, timeout_s=10))


def test_same_seed_same_trials_any_worker_count_and_merged_shards_equal_the_whole(importable, tmp_path):
    trials = plan()
    cfg = config(replan=2)
    runs = {}
    for name, workers in (("a", 2), ("b", 1)):
        outcome = evaluate(
            trials, RUN, TASKS, cfg, tmp_path / name, workers=workers, timeout_s=30, plan_size=len(trials), quiet=True
        )
        runs[name] = read_results(str(outcome.path))
    (_, summary, records), (_, _, again) = runs["a"], runs["b"]
    assert [without(r, "wall_s") for r in records] == [without(r, "wall_s") for r in again]
    assert [r["index"] for r in records] == list(range(10))
    assert summary["complete"] and not summary["interrupted"] and summary["n_done"] == 10
    rates = [summary["tasks"][t]["success_rate"] for t in TASKS]
    assert 0 < summary["overall"]["n_success"] < 10, rates  # the noise makes some fail
    assert summary["tasks"]["reach_a"]["ci95"] == pytest.approx(wilson(summary["tasks"]["reach_a"]["n_success"], 5))
    assert "| **overall** |" in markdown_table(summary)
    clipped = [r["clipped_steps"] for r in records]
    assert summary["overall"]["clipped_steps"] == sum(clipped) > 0 and summary["overall"]["n_steps"] == sum(
        r["steps"] for r in records
    )
    assert summary["overall"]["n_clipped_trials"] == sum(c > 0 for c in clipped)
    reach_a = summary["tasks"]["reach_a"]
    assert reach_a["clipped_steps"] == sum(r["clipped_steps"] for r in records if r["task"] == "reach_a")
    assert f"| {reach_a['clipped_steps']}/{reach_a['n_steps']} |" in markdown_table(summary)

    for i in range(2):
        part = trials[i::2]
        evaluate(
            part,
            RUN,
            TASKS,
            cfg,
            tmp_path / f"s{i}",
            workers=1,
            timeout_s=30,
            plan_size=len(trials),
            shard=f"{i}/2",
            quiet=True,
        )
    shard_summary = read_results(str(tmp_path / "s0"))[1]
    assert shard_summary["shard"] == "0/2" and shard_summary["n_planned"] == 5 and shard_summary["complete"]
    merged, rows, warnings = merge([str(tmp_path / "s1"), str(tmp_path / "s0")], tmp_path / "m")
    assert not warnings
    drop = ("shard", "merged_from", "wall_s")
    assert without(merged, *drop) == without(summary, *drop)
    assert [without(r, "wall_s") for r in rows] == [without(r, "wall_s") for r in records]
    partial, _, warnings = merge([str(tmp_path / "s0")], tmp_path / "m")
    assert not partial["complete"] and "5 of 10 trials are missing" in warnings[0]
    with pytest.raises(InputError, match="is in both"):
        merge([str(tmp_path / "s0"), str(tmp_path / "s0")], tmp_path / "m")
    with pytest.raises(InputError, match="not shards of one run: seed"):
        evaluate(
            trials[:1],
            {**RUN, "seed": 1},
            TASKS,
            cfg,
            tmp_path / "other",
            workers=1,
            timeout_s=30,
            plan_size=len(trials),
            shard="1/2",
            quiet=True,
        )
        merge([str(tmp_path / "s0"), str(tmp_path / "other")], tmp_path / "m")
    with pytest.raises(InputError, match="exists; pass --overwrite"):
        evaluate(trials, RUN, TASKS, cfg, tmp_path / "a", workers=1, timeout_s=30, plan_size=10, quiet=True)


DRIVER = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal: a shell's background job ignores it
sys.path.insert(0, {root!r})
from tests.advdex_eval.test_runner import RUN, TASKS, config, plan
from advdex_eval.runner.run import evaluate
trials = plan(per_task=None)
outcome = evaluate(trials, RUN, TASKS, config("SlowPolicy", {noise!r}), {out!r}, workers=1,
                   timeout_s=60, plan_size=len(trials), quiet=True)
sys.exit(130 if outcome.interrupted else 0)
"""


def _start_driver(tmp_path, out, noise):
    script = DRIVER.format(root=str(ROOT), out=str(out), noise=noise)
    return subprocess.Popen(
        [sys.executable, "-c", script], cwd=tmp_path, stderr=subprocess.PIPE, text=True, start_new_session=True
    )


def _wait_for_records(out: Path, n: int, process) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        partial = list(out.glob(".trials.jsonl.tmp-*"))
        if partial and len(partial[0].read_text().splitlines()) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"no {n} records in time: {process.stderr.read() if process.poll() is not None else ''}")


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "SIGKILL"])  # to the whole process group, as Ctrl-C does
def test_interrupted_runs_write_what_finished_and_killed_runs_leave_no_half_file(tmp_path, how):
    out = tmp_path / "out"
    process = _start_driver(tmp_path, out, noise="0.5")  # 0.15 s a trial
    _wait_for_records(out, 2, process)
    os.killpg(process.pid, getattr(signal, how))
    code = process.wait(30)
    if how == "SIGKILL":
        assert code == -signal.SIGKILL
        assert not (out / "trials.jsonl").exists() and not (out / "summary.json").exists()
        return
    errors = process.stderr.read()
    assert code == 130 and "Traceback" not in errors, (code, errors)
    _, summary, records = read_results(str(out))
    assert summary["interrupted"] and not summary["complete"] and 2 <= summary["n_done"] < 40
    assert len(records) == summary["n_done"] and not list(out.glob(".*"))


def test_a_camera_that_fails_costs_the_video_not_the_trial(importable, tmp_path):
    trials = plan(per_task=2)
    outcome = evaluate(
        trials, RUN, TASKS, config(video=1), tmp_path / "v", workers=1, timeout_s=30, plan_size=len(trials), quiet=True
    )
    _, summary, records = read_results(str(outcome.path))
    assert [r["status"] != "error" for r in records] == [True] * 4 and summary["overall"]["n_error"] == 0
    assert [("video_error" in r, "video" in r) for r in records] == [(True, False), (False, False)] * 2
    assert "has no attribute 'model'" in records[0]["video_error"]  # the fake env has no MuJoCo model
    assert (tmp_path / "v" / "videos").is_dir()


def test_gif_when_no_mp4_encoder(tmp_path, monkeypatch):
    import imageio.v3 as iio

    from advdex_eval.runner import video

    frames = [np.full((15, 20, 3), 10 * k, np.uint8) for k in range(5)]
    assert video.write_video(frames, tmp_path / "a", 10).name == "a.mp4"
    monkeypatch.setattr(video, "mp4_available", lambda: False)
    path = video.write_video(frames, tmp_path / "a", 10)
    assert path.name == "a.gif" and iio.imread(path).shape == (5, 16, 20, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "a.mp4"]
    with pytest.raises(ValueError, match="no frames"):
        video.write_video([], tmp_path / "b", 10)


def test_a_policy_with_observe_sees_every_control_step():
    """observe() gets the reset's observation and every step's, so a policy with a state history acts on the
    states just before the current one, not on those of its last replanning step."""

    class Observing(GoalPolicy):
        def reset(self, task, instruction):
            super().reset(task, instruction)
            self.seen, self.acted_on = [], []

        def observe(self, observation):
            self.seen.append(observation["time"])

        def act(self, observation):
            self.acted_on.append((observation["time"], self.seen[-1]))
            return super().act(observation)

    policy = Observing(None, "0.5")
    record = run_trial(FakeEnv("reach_a"), policy, plan()[1], replan=3)
    assert policy.seen == pytest.approx(np.arange(record["steps"] + 1) / 10)
    assert all(now == last for now, last in policy.acted_on) and len(policy.acted_on) == policy.acts > 1
