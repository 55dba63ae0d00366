"""advdex-eval demos: what a demonstration file holds per embodiment (keys, shapes, frames = the reset + one per
control step), the MANO labels through jaas-map back to the simulator's JAAS state, fingertip tactile, video
labels (noise of a few mm / degrees, invalid frames that jaas-map masks, a jittered camera), the seeding, the run
(first N successes whatever the workers, failures reported, overwrite), bad input, and the pipe into jaas-map.

Episodes come from a tiny test policy that really presses the button of press_button with every hand
(tests/advdex_eval/press_policy.py), at 32 px; the scripted planner's pipe test skips until it is importable."""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import importlib
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from tests.advdex_eval.press_policy import TARGET, PressPolicy
from tests.conftest import invoke, shell

from advdex_common.errors import InputError
from advdex_eval import demos
from advdex_eval.cli import main
from advdex_eval.demo_recorder import Recorder, RecordSettings, fingertip_geoms, video_env
from advdex_eval.demo_run import episode_spec, record_demos
from advdex_eval.env import TaskEnv
from advdex_eval.labels import VIDEO_NOISE, video_labels
from advdex_eval.runner.execute import run_trial
from advdex_eval.runner.plan import Trial
from advdex_eval.runner.registry import POLICIES, PolicyContext, PolicyEntry, PolicySpec
from advdex_eval.runner.workers import WorkerConfig
from advdex_eval.sim.render import rendering_error
from advdex_eval.tasks import TASKS, protocol
from jaas_map.cli import main as jaas_map

ROOT = Path(__file__).resolve().parents[2]
TASK = "press_button"
SIZE = 32
WIDTH = {"mano": None, "dexh13": 19, "gripper": 7}


@pytest.fixture(autouse=True)
def press_registered(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the spawned workers import the policy by name
    monkeypatch.setitem(POLICIES, "press", PolicyEntry(TARGET, None, "presses the button (tests)"))


@pytest.fixture(autouse=True)
def needs_rendering():
    if rendering_error():
        pytest.skip(rendering_error())


def record_one(tmp_path: Path, embodiment: str, labels: str = "glove", seed: int = 0, k: int = 0):
    """One press_button episode recorded by the Recorder on run_trial, as a worker does; also the JAAS state of
    env.observation() at every frame. Returns (record, arrays of the file, states)."""
    domain = "human_video" if labels == "video" else demos.DOMAINS[embodiment]
    context = PolicyContext(embodiment, (TASK,), 10.0, seed)
    config = WorkerConfig(
        PolicySpec("press", TARGET),
        context,
        embodiment=embodiment,
        image_size=SIZE,
        watch_argument=RecordSettings(str(tmp_path), labels, domain, True, seed),
    )
    recorder = Recorder(config)
    make = video_env if labels == "video" else TaskEnv
    env = make(TASK, embodiment=embodiment, image_size=SIZE, render=False)
    trial = Trial(k, k, episode_spec(TASK, seed, k))
    states = []
    recorder.begin(trial)
    try:
        record = run_trial(
            env,
            PressPolicy(context),
            trial,
            replan=8,
            watch=lambda e: (recorder(e), states.append(e.observation()["state"])),
        )
        record |= recorder.finish(record)
    finally:
        recorder.close()
        env.close()
    with np.load(tmp_path / record["file"]) as data:
        arrays = {key: data[key] for key in data.files}
    return record, arrays, np.stack(states)


# --- the files --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("embodiment", ["mano", "dexh13", "gripper"])
def test_a_file_holds_the_episode_from_the_simulator(tmp_path, embodiment):
    record, a, states = record_one(tmp_path, embodiment)
    assert record["status"] == "success" and record["file"] == "press_button-0000.npz"
    frames = record["steps"] + 1  # the reset, then the state after every control step
    assert record["frames"] == frames == len(states)
    if embodiment == "mano":
        assert a["transl"].shape == (frames, 3) and a["global_orient"].shape == (frames, 3)
        assert a["hand_pose"].shape == (frames, 45) and a["transl"].dtype == np.float32
        assert a["tactile"].shape == (frames, 5) and "qpos" not in a
    else:
        assert a["qpos"].shape == (frames, WIDTH[embodiment]) and "tactile" not in a and "transl" not in a
    assert a["images"].shape == (frames, SIZE, SIZE, 3) and a["images"].dtype == np.uint8
    assert a["images"].std() > 5 and np.abs(np.diff(a["images"].astype(int), axis=0)).max() > 0  # the hand moves
    assert a["object_points"].shape == (1024, 3) and a["object_pose"].shape == (frames, 7)
    np.testing.assert_allclose(np.linalg.norm(a["object_pose"][:, 3:], axis=1), 1.0, atol=1e-5)
    assert str(a["instruction"]) == "press the red button" and str(a["task"]) == TASK and str(a["side"]) == "right"
    assert float(a["fps"]) == 10.0 and str(a["domain"]) == demos.DOMAINS[embodiment]
    np.testing.assert_allclose(a["time"], 0.1 * np.arange(frames), atol=1e-9)  # the first frame is the reset
    assert str(a["object_body"]) == "button" and a["object_pose"][-1, 2] < a["object_pose"][0, 2] - 0.008  # pressed
    assert bool(a["success"]) and int(a["episode_seed"]) == episode_spec(TASK, 0, 0).seed
    assert a["camera_pose"].shape == (7,)


def test_mano_labels_through_jaas_map_reproduce_the_simulator_state(tmp_path):
    from advdex_common.store import open_store
    from jaas_map.convert import ConvertOptions, convert

    record, a, states = record_one(tmp_path, "mano")
    store = open_store(
        convert([str(tmp_path / record["file"])], str(tmp_path / "s.zarr"), ConvertOptions(source="mano", quiet=True))
    )
    np.testing.assert_allclose(store.load("jaas")[:, :54], states[:, :54], atol=1e-5)
    assert store.load("jaas_mask")[:, :54].all() and not store.load("jaas_mask")[:, 54:].any()
    assert store.domains == ["human_glove"] and store.tasks == [TASK] and store.has_tactile
    assert np.abs(np.diff(a["transl"], axis=0)).max() > 0.005  # the hand moved


def test_tactile_is_the_fingertip_normal_force(tmp_path):
    _, a, _ = record_one(tmp_path, "mano")
    tactile = a["tactile"]
    assert (tactile >= 0).all() and not tactile[0].any()  # at home nothing touches
    assert tactile[-1, 2] > 1.0  # the middle fingertip presses the 2 N spring at the end
    assert tactile[:, [0, 1, 4]].max() < tactile[-1, 2]
    env = TaskEnv(TASK, embodiment="mano", image_size=SIZE, render=False)
    try:
        tips = fingertip_geoms(env.model)
        assert len(tips) == 5 and all(len(t) > 0 for t in tips) and not set(tips[0]) & set(tips[1])
    finally:
        env.close()


# --- video labels -----------------------------------------------------------------------------------------------


def test_video_label_noise_is_correlated_few_mm_and_degrees_with_dropouts():
    frames = 2000
    rng = np.random.default_rng(0)
    transl = rng.normal(0, 0.1, (frames, 3))
    orient = Rotation.random(frames, random_state=1).as_rotvec()
    pose = rng.normal(0, 0.3, (frames, 45))
    out = video_labels(transl, orient, pose, 10.0, np.random.default_rng(7))
    valid = out["valid"]
    assert valid[0] and 0.02 < (~valid).mean() < 0.15
    error = (out["transl"] - transl)[valid]
    assert 0.002 < np.sqrt((error**2).mean(axis=0)).mean() < 0.005  # a few mm per axis
    lag1 = np.corrcoef(error[:-1, 0], error[1:, 0])[0, 1]
    assert lag1 > 0.5  # temporally correlated (not white)

    def degrees(a, b):
        return np.degrees(
            (Rotation.from_rotvec(a.reshape(-1, 3)).inv() * Rotation.from_rotvec(b.reshape(-1, 3))).magnitude()
        )

    assert 1.5 < np.median(degrees(out["global_orient"][valid], orient[valid])) < 6
    assert 2 < np.median(degrees(out["hand_pose"][valid], pose[valid])) < 8
    held = np.flatnonzero(~valid)[0]
    np.testing.assert_array_equal(out["transl"][held], out["transl"][held - 1])  # invalid frames hold, finite
    again = video_labels(transl, orient, pose, 10.0, np.random.default_rng(7))
    np.testing.assert_array_equal(again["hand_pose"], out["hand_pose"])


def test_video_demos_differ_from_glove_by_the_noise_and_jaas_map_masks_dropped_frames(tmp_path):
    from advdex_common.store import open_store
    from jaas_map.convert import ConvertOptions, convert

    for seed in range(8):  # the first seed whose episode 0 has dropped frames (they are seeded per episode)
        video_record, video, _ = record_one(tmp_path / f"v{seed}", "mano", "video", seed)
        if (~video["valid"]).any():
            break
    glove_record, glove, _ = record_one(tmp_path / "g", "mano", "glove", seed)
    assert len(glove["transl"]) == len(video["transl"])  # the same episode: the camera does not move the physics
    valid = video["valid"]
    assert valid.dtype == bool and valid[0] and (~valid).any()
    assert video_record["invalid_frames"] == int((~valid).sum())
    error_mm = 1000 * np.linalg.norm(video["transl"] - glove["transl"], axis=1)[valid]
    assert 0.5 < np.median(error_mm) < 15
    orient = Rotation.from_rotvec(video["global_orient"]).inv() * Rotation.from_rotvec(glove["global_orient"])
    assert 0.3 < np.median(np.degrees(orient.magnitude()[valid])) < 10
    assert "tactile" not in video and str(video["domain"]) == "human_video"  # video has no glove
    shift = np.linalg.norm(video["camera_pose"][:3] - glove["camera_pose"][:3])
    assert 0.001 < shift <= 2 * np.sqrt(3) * VIDEO_NOISE.camera_position_sd_m + 1e-6  # the camera was moved
    assert np.abs(video["images"][0].astype(int) - glove["images"][0].astype(int)).mean() > 1
    store = open_store(
        convert(
            [str(tmp_path / f"v{seed}" / video_record["file"])],
            str(tmp_path / "v.zarr"),
            ConvertOptions(source="mano", quiet=True),
        )
    )
    mask = store.load("jaas_mask")
    assert not mask[~valid].any() and mask[valid][:, :54].all()
    assert store.domains == ["human_video"]


def test_camera_jitter_moves_only_the_camera_per_seed():
    spec = protocol(TASK, 0)[0]
    plain = TaskEnv(TASK, "gripper", image_size=SIZE, render=False)
    jittered = TaskEnv(TASK, "gripper", image_size=SIZE, render=False, camera_jitter=(0.03, 3.0))
    try:
        plain.reset(spec)
        jittered.reset(spec)
        np.testing.assert_array_equal(plain.data.qpos, jittered.data.qpos)  # the same scene
        assert not plain.camera_shift.any() and np.abs(jittered.camera_shift).max() > 0
        assert (np.abs(jittered.camera_shift) <= 2 * np.array([0.03] * 3 + [3.0] * 2) + 1e-12).all()
        first = jittered.camera_shift.copy()
        jittered.reset(protocol(TASK, 0)[1])
        assert not np.allclose(first, jittered.camera_shift)  # varied per episode
        jittered.reset(spec)
        np.testing.assert_array_equal(first, jittered.camera_shift)  # reproducible
        assert np.abs(jittered.data.cam_xpos[0] - plain.data.cam_xpos[0]).max() > 0
    finally:
        plain.close()
        jittered.close()
    with pytest.raises(InputError, match="camera_jitter"):
        TaskEnv(TASK, "gripper", render=False, camera_jitter=(-1.0, 2.0))


# --- the run ----------------------------------------------------------------------------------------------------


def test_episode_seeds_are_reproducible_and_not_the_evaluation_trials():
    specs = [episode_spec("grasp_single", 0, k) for k in range(20)]
    assert [s.region for s in specs[:5]] == [0, 1, 2, 3, 0]
    assert specs == [episode_spec("grasp_single", 0, k) for k in range(20)]
    assert len({s.seed for s in specs}) == 20
    assert not {s.seed for s in specs} & {t.seed for t in protocol("grasp_single", 0)}
    assert specs[0].seed != episode_spec("grasp_single", 1, 0).seed != episode_spec("push_cube", 0, 0).seed
    assert episode_spec("grasp_single", 0, 3, "unseen_env").seed == specs[3].seed  # the variant changes the look


def test_workers_keep_the_same_first_successes_and_summary(tmp_path):
    args = dict(embodiment="gripper", task=TASK, n=2, policy="press", image_size=SIZE, quiet=True)
    local = record_demos(out=tmp_path / "local", workers=0, **args)
    pooled = record_demos(out=tmp_path / "pool", workers=2, **args)
    assert local.complete and pooled.complete and not local.interrupted
    assert (
        [p.name for p in local.files]
        == [p.name for p in pooled.files]
        == [
            "press_button-0000.npz",
            "press_button-0001.npz",
        ]
    )
    for a, b in zip(local.files, pooled.files, strict=True):
        with np.load(a) as x, np.load(b) as y:
            for key in x.files:
                np.testing.assert_array_equal(x[key], y[key], err_msg=key)
    summary = json.loads((tmp_path / "pool" / "demos.json").read_text())
    assert (
        summary["n_success"] == 2 and summary["n_failures"] == 0 and summary["files"] == [p.name for p in local.files]
    )
    assert summary["domain"] == "gripper" and summary["variant"] == "default" and summary["frames"] > 20
    assert not [p for p in (tmp_path / "pool").iterdir() if p.name.startswith(".")]  # no staging left


def test_failures_are_counted_and_too_few_successes_exit_1(tmp_path):
    code, out, err = invoke(
        main,
        "demos",
        "--embodiment",
        "dexh13",
        "--task",
        "grasp_single",
        "-n",
        "1",
        "--out",
        str(tmp_path / "d"),
        "--policy",
        "random",
        "--image-size",
        str(SIZE),
        "--time-limit",
        "0.3",
        "--max-attempts",
        "2",
        "--workers",
        "0",
        "--json",
    )
    assert code == 1 and "error: only 0 of 1 grasp_single demonstrations succeeded in 2 episodes" in err
    summary = json.loads(out)
    assert summary["n_failures"] == 2 and summary["n_success"] == 0 and not summary["complete"]
    assert all("not in the box" in f["reason"] for f in summary["failures"])
    assert [f["episode"] for f in summary["failures"]] == [0, 1] and not list((tmp_path / "d").glob("*.npz"))
    assert json.loads((tmp_path / "d" / "demos.json").read_text())["n_failures"] == 2


def test_overwrite_and_keep_failures(tmp_path):
    base = [
        "demos",
        "--embodiment",
        "gripper",
        "--task",
        TASK,
        "--image-size",
        str(SIZE),
        "--workers",
        "0",
        "--quiet",
        "--out",
        str(tmp_path / "d"),
        "--policy",
    ]
    code, out, _ = invoke(main, *base, "press", "-n", "2")
    assert code == 0 and out.split() == [str(tmp_path / "d" / f"press_button-000{k}.npz") for k in range(2)]
    code, _, err = invoke(main, *base, "press", "-n", "1")
    assert code == 2 and "demos.json exists; pass --overwrite" in err
    code, out, _ = invoke(main, *base, "press", "-n", "1", "--overwrite")
    assert code == 0 and sorted(p.name for p in (tmp_path / "d").glob("*.npz")) == ["press_button-0000.npz"]
    code, out, _ = invoke(
        main,
        *base,
        "random",
        "-n",
        "1",
        "--overwrite",
        "--keep-failures",
        "--max-attempts",
        "1",
        "--time-limit",
        "0.2",
        "--json",
    )
    assert code == 1 and json.loads(out)["failures"][0]["file"] == "failures/press_button-0000.npz"
    with np.load(tmp_path / "d" / "failures" / "press_button-0000.npz") as data:
        assert not bool(data["success"]) and len(data["qpos"]) == 3
    assert not list((tmp_path / "d").glob("*.npz"))  # the previous run's demonstrations were replaced


# --- bad input --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--embodiment", "robot", "--task", TASK], "unknown embodiment 'robot'; expected one of mano, dexh13"),
        (["--embodiment", "mano", "--task", "juggle"], "unknown task 'juggle'; expected one of grasp_single"),
        (["--embodiment", "dexh13", "--task", TASK, "--labels", "video"], "--labels video is for the human hand"),
        (["--embodiment", "mano", "--task", TASK, "--labels", "mocap"], "unknown --labels 'mocap'; expected one of"),
        (
            ["--embodiment", "mano", "--task", "push_cube", "--objects", "unseen"],
            "task 'push_cube' has no unseen_objects variant (--objects unseen); it has --env shifted, --env hoi4d; "
            "--objects unseen "
            "works for grasp_single, grasp_multi",
        ),
        (
            ["--embodiment", "mano", "--task", "grasp_single", "--objects", "unseen", "--env", "shifted"],
            "no task variant has both",
        ),
        (["--embodiment", "mano", "--task", TASK, "--env", "moon"], "unknown --env 'moon'; expected one of default"),
        (["--embodiment", "mano", "--task", TASK, "--policy", "nope"], "unknown policy 'nope'"),
        (["--embodiment", "mano", "--task", TASK, "--control-hz", "7"], "the control rate must divide it"),
        (["--embodiment", "mano", "--task", TASK, "--max-attempts", "1"], "--max-attempts 1 is less than -n 2"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    code, out, err = invoke(main, "demos", *args, "-n", "2", "--out", str(tmp_path / "d"))
    assert code == 2 and out == "" and err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert message in err
    assert not (tmp_path / "d").exists()


def test_table1_splits_are_variants_of_demos():
    assert demos.variant_for("grasp_single", objects="omnishare") == "omnishare_unseen"
    assert demos.variant_for("grasp_single", env="hoi4d") == "hoi4d"


def test_help_says_which_tasks_have_which_variant():
    having = {v: [n for n, t in TASKS.items() if v in t.variants] for v in ("unseen_objects", "unseen_env")}
    assert having["unseen_objects"] == ["grasp_single", "grasp_multi"]
    assert demos.OBJECTS_HELP.endswith("(grasp_single and grasp_multi have it)")
    assert len(having["unseen_env"]) == len(TASKS) and "every task" in demos.ENV_HELP


# --- pipes ------------------------------------------------------------------------------------------------------


def demos_pipe(demos: list[str], source: str, cwd: Path, in_shell: bool) -> dict:
    """``advdex-eval demos ... | jaas-map --from SOURCE --out s.zarr | jaas-map inspect --json`` in a shell, or the
    same three commands in this process (``cwd`` its working directory), each one's stdout the next one's stdin."""
    commands = [
        (main, ["demos", *demos, "--quiet"]),
        (jaas_map, ["--from", source, "--out", "s.zarr", "--quiet"]),
        (jaas_map, ["inspect", "--json"]),
    ]
    if in_shell:
        tools = {main: "advdex-eval", jaas_map: "jaas-map"}
        pipe = " | ".join(f"{tools[tool]} {' '.join(args)}" for tool, args in commands)
        return json.loads(shell(pipe, cwd, check=True, timeout=600).stdout)
    piped = ""
    for tool, args in commands:
        result = invoke(tool, *args, stdin=piped)
        assert result.code == 0, result.stderr
        piped = result.stdout
    return json.loads(piped)


def test_demos_pipe_into_jaas_map_and_inspect(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    demos = [
        "--embodiment",
        "mano",
        "--task",
        TASK,
        "-n",
        "2",
        "--out",
        "d",
        "--policy",
        "press",
        "--image-size",
        str(SIZE),
        "--workers",
        "0",
    ]
    summary = demos_pipe(demos, "mano", tmp_path, in_shell=False)
    assert summary["domains"] == {"human_glove": {"episodes": 2, "frames": summary["frames"]}}
    assert summary["tasks"][TASK]["episodes"] == 2 and summary["image"] == [SIZE, SIZE, 3]
    assert summary["tactile"] == 5 and summary["object_points"] == [1024, 3] and summary["object_pose"]


def scripted_missing() -> str | None:
    """Why the scripted planner cannot be used yet, or None."""
    entry = POLICIES.get("scripted")
    if entry is None:
        return "the scripted policy is not registered yet (advdex_eval.runner.registry.POLICIES)"
    module, _, name = entry.target.partition(":")
    try:
        getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as err:
        return f"the scripted policy is registered but {entry.target} does not import yet ({err})"
    return None


@pytest.mark.parametrize(
    ("embodiment", "source", "domain"),
    [("mano", "mano", "human_glove"), ("dexh13", "dexh13", "dexh13"), ("gripper", "gripper", "gripper")],
)
def test_scripted_demos_pipe_into_jaas_map(tmp_path, monkeypatch, embodiment, source, domain):
    if scripted_missing():
        pytest.skip(scripted_missing())
    monkeypatch.chdir(tmp_path)
    demos = [
        "--embodiment",
        embodiment,
        "--task",
        "grasp_single",
        "-n",
        "2",
        "--out",
        "d",
        "--image-size",
        str(SIZE),
        "--workers",
        "0",
    ]
    summary = demos_pipe(demos, source, tmp_path, in_shell=embodiment == "mano")  # the README's pipe, in a shell
    assert summary["domains"] == {domain: {"episodes": 2, "frames": summary["frames"]}}
    assert summary["tasks"]["grasp_single"]["episodes"] == 2 and summary["image"] == [SIZE, SIZE, 3]
    assert summary["object_points"] == [1024, 3] and summary["object_pose"]
    assert summary["tactile"] == (5 if embodiment == "mano" else None)
