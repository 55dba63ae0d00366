"""Simulated demonstrations: ``advdex-eval demos`` (docs/advdex-eval.md, "Demonstrations").

A policy (the scripted planner by default) runs TaskEnv episodes through the trial runner (``run_trial`` in the
runner's worker processes); a watcher (``Recorder``) records every control step from the simulator, and each
successful episode becomes one native ``.npz`` that ``jaas-map`` reads: MANO parameters for the human hand,
``qpos`` for the DexH13 and the gripper, with the camera images, the target object's points and pose, the
instruction, and for the human hand the fingertip contact forces as ``tactile`` (like the paper's glove).

Episode k of a task has the seed SeedSequence([seed, crc32(task), k % 4, k // 4, DEMO_STREAM]) and the region
k % 4 (protocol-style, but its own stream: demonstrations never replay the evaluation trials of the same seed);
the embodiment and the labels are not in it, so one seed gives the same scenes to every hand. Episodes are tried
in order until N succeed (or ``max_attempts``); the files kept are the first N successes in episode order,
whatever the number of workers.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from advdex_common.cli import note
from advdex_common.errors import InputError
from advdex_common.files import check_new, write_atomic, write_json
from advdex_eval.runner.video import Camera

EMBODIMENTS = {"human": "mano", "dexh13": "dexh13", "gripper": "gripper"}  # --embodiment -> TaskEnv's name
OBJECTS = {"seen": "default", "unseen": "unseen_objects"}  # --objects -> variant
ENVS = {"default": "default", "shifted": "unseen_env"}  # --env -> variant
LABELS = ("glove", "video")
DOMAINS = {"mano": "human_glove", "dexh13": "dexh13", "gripper": "gripper"}
VIDEO_DOMAIN = "human_video"
DEMO_STREAM = zlib.crc32(b"advdex-eval demos")
PHYSICS_HZ = 500.0
SUMMARY = "demos.json"
FAILURES = "failures"
FINGERS = ("thumb", "index", "middle", "ring", "pinky")  # tactile columns
FORMAT, VERSION = "advdex-eval-demos", 1


# ------------------------------------------------------------------------------------------------ choices


def variant_for(task: str, objects: str = "seen", env: str = "default") -> str:
    """The task variant of ``--objects`` and ``--env``; InputError when the task lacks it (listing valid ones)."""
    from advdex_eval.tasks import get_task

    spec = get_task(task)
    if objects not in OBJECTS:
        raise InputError(f"unknown --objects {objects!r}; expected one of {', '.join(OBJECTS)}")
    if env not in ENVS:
        raise InputError(f"unknown --env {env!r}; expected one of {', '.join(ENVS)}")
    if objects != "seen" and env != "default":
        raise InputError("no task variant has both unseen objects and the shifted environment; pick one of "
                         "--objects unseen, --env shifted")  # fmt: skip
    variant = OBJECTS[objects] if objects != "seen" else ENVS[env]
    if variant not in spec.variants:
        flag = f"--objects {objects}" if objects != "seen" else f"--env {env}"
        valid = [f"--objects {o}" for o, v in OBJECTS.items() if v in spec.variants and o != "seen"]
        valid += [f"--env {e}" for e, v in ENVS.items() if v in spec.variants and e != "default"]
        having = [name for name, t in _tasks().items() if variant in t.variants]
        raise InputError(f"task {task!r} has no {variant} variant ({flag}); it has {', '.join(valid) or 'none'}; "
                         f"{flag} works for {', '.join(having)}")  # fmt: skip
    return variant


def _tasks() -> dict:
    from advdex_eval.tasks import TASKS

    return TASKS


def episode_spec(task: str, seed: int, k: int, variant: str = "default"):
    """Episode k's TrialSpec: region k % 4, seed from (seed, task, region, k // 4) in the demos' own stream."""
    from advdex_eval.tasks import TrialSpec
    from advdex_eval.tasks.base import N_REGIONS

    region, config = k % N_REGIONS, k // N_REGIONS
    entropy = [int(seed), zlib.crc32(task.encode()), region, config, DEMO_STREAM]
    return TrialSpec(task, region, int(np.random.SeedSequence(entropy).generate_state(1)[0]), variant)


def file_name(task: str, k: int) -> str:
    return f"{task}-{k:04d}.npz"


# ------------------------------------------------------------------------------------------------ recording


@dataclass(frozen=True)
class RecordSettings:
    """What the Recorder writes, and where (the watcher argument of the runner's WorkerConfig)."""

    staging: str  # directory the files are written into (the run moves the kept ones into --out)
    labels: str = "glove"  # glove | video (human only)
    domain: str = "human_glove"
    keep_failures: bool = False  # also write failed episodes (under FAILURES/)
    seed: int = 0  # the run's --seed (written into the files)


def fingertip_geoms(model, prefix: str = "right/") -> list[np.ndarray]:
    """The geoms of each fingertip link (the bodies that carry ``<finger>_tip`` sites), thumb..pinky."""
    import mujoco

    out = []
    for finger in FINGERS:
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{prefix}{finger}_tip")
        if site < 0:
            raise InputError(f"the model has no site {prefix}{finger}_tip (tactile needs the human hand)")
        out.append(np.flatnonzero(model.geom_bodyid == model.site_bodyid[site]))
    return out


def fingertip_forces(model, data, tips: list[np.ndarray]) -> np.ndarray:
    """(len(tips),) the normal contact force (N) on each fingertip's geoms: mj_contactForce summed over the
    active contacts that involve them (a contact between two fingertips counts for both)."""
    import mujoco

    out = np.zeros(len(tips))
    n = data.ncon
    if not n:
        return out
    geoms = data.contact.geom[:n]
    active = data.contact.efc_address[:n] >= 0
    wrench = np.zeros(6)
    for finger, ids in enumerate(tips):
        for i in np.flatnonzero(active & np.isin(geoms, ids).any(axis=1)):
            mujoco.mj_contactForce(model, data, int(i), wrench)
            out[finger] += wrench[0]
    return out


def camera_world_pose(model, data, name: str = "main") -> np.ndarray:
    """(7,) position + quaternion (w-first) of a camera in the world (MuJoCo cameras look along their -z)."""
    import mujoco

    camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.cam_xmat[camera])
    return np.concatenate([data.cam_xpos[camera], quat])


class Recorder:
    """The runner's watcher for demonstrations: called after the reset and after every control step, it keeps
    the state of that moment (= the state before the next step's action, as a logger records it); ``finish``
    writes the episode's .npz when it succeeded (or always, with ``keep_failures``)."""

    def __init__(self, config):
        self.settings: RecordSettings = config.watch_argument
        self.fps = float(config.control_hz)
        self.images = Camera(config.image_size)
        self._tips: tuple[object, list[np.ndarray]] | None = None

    def begin(self, trial) -> None:
        self.trial, self.env = trial, None
        self.native, self.image, self.object_pose, self.tactile, self.time = [], [], [], [], []
        self.commands: list[np.ndarray] = []

    def __call__(self, env) -> None:
        if self.env is None:
            self.env = env
            self.points, self.body = env.task.target_points(env.info)
            self.camera = camera_world_pose(env.model, env.data)
            self.human = env.embodiment_name == "mano"
        if env.command is not None:  # the command that led to this moment, from the state before it
            self.commands.append(env.command)
        self.native.append(env.hand.read_native(env.data))
        self.image.append(self.images(env))
        self.object_pose.append(env.object_pose(self.body))
        self.time.append(float(env.data.time))
        if self.human and self.settings.labels == "glove":
            if self._tips is None or self._tips[0] is not env.model:
                self._tips = (env.model, fingertip_geoms(env.model))
            self.tactile.append(fingertip_forces(env.model, env.data, self._tips[1]))

    def finish(self, record: dict) -> dict:
        out = {"frames": len(self.native)}
        if not self.native or not (record["status"] == "success" or self.settings.keep_failures):
            return out
        arrays = self.arrays(record)
        folder = Path(self.settings.staging) / ("" if record["status"] == "success" else FAILURES)
        name = file_name(self.trial.spec.task, self.trial.number)
        write_atomic(folder / name, lambda tmp: _savez(tmp, arrays))
        out["file"] = name if record["status"] == "success" else f"{FAILURES}/{name}"
        if "valid" in arrays:
            out["invalid_frames"] = int((~arrays["valid"]).sum())
        return out

    def arrays(self, record: dict) -> dict[str, np.ndarray]:
        """The episode's .npz arrays (docs/advdex-eval.md, "Demonstrations")."""
        env, spec, native = self.env, self.trial.spec, np.stack(self.native)
        out: dict[str, np.ndarray] = {}
        if self.human:
            labels = {"transl": native[:, 0:3], "global_orient": native[:, 3:6], "hand_pose": native[:, 6:51]}
            if self.settings.labels == "video":
                from advdex_eval.labels import video_labels

                rng = np.random.default_rng([int(spec.seed), DEMO_STREAM, 1])
                labels = video_labels(**labels, fps=self.fps, rng=rng)
            out |= {k: (v if k == "valid" else v.astype(np.float32)) for k, v in labels.items()}
        else:
            out["qpos"] = native.astype(np.float32)
            if self.commands:  # action[t] = the command given at frame t; the last frame repeats the one before
                commands = np.stack([*self.commands, self.commands[-1]])
                out["action"] = commands.astype(np.float32)
        out |= {
            "side": np.array("right"),
            "fps": np.array(self.fps),
            "images": np.stack(self.image).astype(np.uint8),
            "instruction": np.array(env.instruction),
            "task": np.array(spec.task),
            "domain": np.array(self.settings.domain),
            "object_points": np.asarray(self.points, np.float32),
            "object_pose": np.stack(self.object_pose).astype(np.float32),
        }
        if self.tactile:
            out["tactile"] = np.stack(self.tactile).astype(np.float32)
        out |= {
            "time": np.asarray(self.time, np.float64),
            "camera_pose": self.camera.astype(np.float32),
            "object_body": np.array(self.body),
            "variant": np.array(spec.variant),
            "episode": np.array(self.trial.number),
            "region": np.array(int(spec.region)),
            "episode_seed": np.array(int(spec.seed), np.int64),
            "run_seed": np.array(int(self.settings.seed), np.int64),
            "success": np.array(record["status"] == "success"),
        }
        return out

    def close(self) -> None:
        self.images.close()


def _savez(path: Path, arrays: dict) -> None:
    with open(path, "wb") as f:  # a file object: np.savez would append ".npz" to a temporary name
        np.savez_compressed(f, **arrays)


def video_env(task: str, **kwargs):
    """TaskEnv with the camera jittered per episode (``--labels video``)."""
    from advdex_eval.env import TaskEnv
    from advdex_eval.labels import VIDEO_NOISE

    return TaskEnv(task, camera_jitter=VIDEO_NOISE.camera_jitter, **kwargs)


# ------------------------------------------------------------------------------------------------ the run


def run_local(trials, config) -> Iterator[dict]:
    """The episodes in this process, one after the other, as a worker runs them (``--workers 0``: no crash or
    timeout protection; for debugging, tests and the bench)."""
    from advdex_eval.runner.registry import build_policy
    from advdex_eval.runner.workers import _Envs, _run, build_watcher

    policy = build_policy(config.policy, config.context)
    envs = _Envs(config, render=getattr(policy, "needs_image", True))
    watcher = build_watcher(config)
    try:
        for trial in trials:
            yield _run(envs, policy, trial, config, None, watcher)
    finally:
        envs.close()
        if watcher is not None:
            watcher.close()


def kept_prefix(records: dict[int, dict], n: int) -> tuple[int, bool]:
    """(K, enough): the episodes 0..K-1 all finished; ``enough`` when the N-th success is episode K-1."""
    k = successes = 0
    while k in records:
        successes += records[k]["status"] == "success"
        k += 1
        if successes == n:
            return k, True
    return k, False


@dataclass(frozen=True)
class DemoOutcome:
    summary: dict
    files: list[Path]  # the kept demonstrations, in episode order
    complete: bool  # N succeeded
    interrupted: bool


def check_request(embodiment: str, task: str, labels: str, objects: str, env: str, n: int,
                  max_attempts: int | None, control_hz: float) -> tuple[str, str, int]:  # fmt: skip
    """Validate the command line; (TaskEnv embodiment, variant, max attempts)."""
    from advdex_eval.sim import EMBODIMENTS as SIM_EMBODIMENTS
    from advdex_eval.tasks import get_task

    if embodiment not in SIM_EMBODIMENTS:
        raise InputError(f"unknown embodiment {embodiment!r}; expected one of {', '.join(SIM_EMBODIMENTS)}")
    get_task(task)
    if labels not in LABELS:
        raise InputError(f"unknown --labels {labels!r}; expected one of {', '.join(LABELS)}")
    if labels == "video" and embodiment != "mano":
        raise InputError(f"--labels video is for the human hand (mano) only (poses estimated from video); "
                         f"--embodiment {embodiment} records its joint positions exactly")  # fmt: skip
    variant = variant_for(task, objects, env)
    if n < 1:
        raise InputError(f"-n must be at least 1, got {n}")
    attempts = 3 * n if max_attempts is None else max_attempts
    if attempts < n:
        raise InputError(f"--max-attempts {attempts} is less than -n {n}")
    ratio = PHYSICS_HZ / control_hz
    if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
        raise InputError(f"--control-hz {control_hz:g}: physics runs at {PHYSICS_HZ:g} Hz, so the control rate must "
                         "divide it (e.g. 10, 20, 25, 50)")  # fmt: skip
    return embodiment, variant, attempts


def record_demos(*, embodiment: str, task: str, n: int, out: Path, objects: str = "seen", env: str = "default",
                 labels: str = "glove", seed: int = 0, policy: str = "scripted", image_size: int = 96,
                 control_hz: float = 10.0, replan: int = 8, workers: int = 1, max_attempts: int | None = None,
                 perturb: float = 0.0, keep_failures: bool = False, time_limit_s: float | None = None,
                 trial_timeout: float = 600.0, overwrite: bool = False,
                 quiet: bool = False) -> DemoOutcome:  # fmt: skip
    """Run the episodes and write the demonstrations into ``out`` (docs/advdex-eval.md, "Demonstrations")."""
    from advdex_eval.runner.perturb import Perturbation
    from advdex_eval.runner.plan import Trial
    from advdex_eval.runner.registry import PolicyContext, resolve_policy
    from advdex_eval.runner.run import _terminate_as_interrupt
    from advdex_eval.runner.workers import WorkerConfig, run_pool, worker_threads

    os.environ.setdefault("MUJOCO_GL", "egl")  # before the task registry imports mujoco (--workers 0 renders here)
    sim, variant, attempts = check_request(embodiment, task, labels, objects, env, n, max_attempts, control_hz)
    if image_size < 8:
        raise InputError(f"--image-size must be at least 8, got {image_size}")
    spec = resolve_policy(policy)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file; expected a directory")
    check_new(out / SUMMARY, overwrite)
    for k in range(attempts):  # a killed run's files (it wrote no summary) are not replaced silently
        check_new(out / file_name(task, k), overwrite)
    domain = VIDEO_DOMAIN if labels == "video" else DOMAINS[sim]
    trials = [Trial(k, k, episode_spec(task, seed, k, variant)) for k in range(attempts)]
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    staging = out / f".demos.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    staging.mkdir()
    settings = RecordSettings(str(staging), labels, domain, keep_failures, seed)
    config = WorkerConfig(spec, PolicyContext(sim, (task,), control_hz, seed), embodiment=sim, variant=variant,
                          image_size=image_size, control_hz=control_hz, physics_hz=PHYSICS_HZ, replan=replan,
                          time_limit_s=time_limit_s, threads=worker_threads(max(1, workers)),
                          perturb=Perturbation(perturb),
                          env_target="advdex_eval.demos:video_env" if labels == "video" else WorkerConfig.env_target,
                          watch="advdex_eval.demos:Recorder", watch_argument=settings)  # fmt: skip
    note(f"demos: {n} {task} demonstrations ({embodiment}, {variant}, {labels} labels) by {spec.label}, up to "
         f"{attempts} episodes on {workers or 'no'} worker(s) -> {out}", quiet=quiet)  # fmt: skip
    start, records, interrupted = time.perf_counter(), {}, False
    try:
        with _terminate_as_interrupt():
            stream = run_local(trials, config) if workers == 0 else run_pool(trials, config, workers, trial_timeout)
            try:
                for record in stream:
                    records[record["index"]] = record
                    _progress(record, records, n, quiet)
                    if kept_prefix(records, n)[1]:
                        break
            finally:
                stream.close()
        done, complete = kept_prefix(records, n)
    except KeyboardInterrupt:
        interrupted = True
        done, complete = kept_prefix(records, n)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        if created and not any(out.iterdir()):
            out.rmdir()
        raise
    try:
        kept = [records[k] for k in range(done)]
        files = _publish(kept, staging, out, overwrite)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    run = {"embodiment": embodiment, "sim_embodiment": sim, "task": task, "objects": objects, "env": env,
           "variant": variant, "labels": labels, "domain": domain, "policy": spec.label, "seed": seed,
           "settings": {"control_hz": control_hz, "physics_hz": PHYSICS_HZ, "image_size": image_size,
                        "replan": replan, "time_limit_s": time_limit_s, "perturb": perturb}}  # fmt: skip
    summary = _summary(run, kept, n, attempts, complete, interrupted, round(time.perf_counter() - start, 2))
    write_json(out / SUMMARY, summary)
    return DemoOutcome(summary, files, complete, interrupted)


def _progress(record: dict, records: dict, n: int, quiet: bool) -> None:
    if quiet:
        return
    status = record["status"]
    what = f"{record.get('frames', '?')} frames" if status == "success" else record.get("reason") or status
    wins = sum(r["status"] == "success" for r in records.values())
    note(f"demos: episode {record['index']} (region {record['region']}): {status}, {what} [{wins}/{n} succeeded]")


def _publish(kept: list[dict], staging: Path, out: Path, overwrite: bool) -> list[Path]:
    """Move the kept episodes' files from the staging directory into ``out`` (renames), and with ``overwrite``
    remove the files of the run it replaces that this one does not write; returns the demonstrations' paths."""
    moves = [r["file"] for r in kept if r.get("file")]
    for name in moves:
        check_new(out / name, overwrite)
    if overwrite:
        for name in set(_previous_files(out)) - set(moves):
            (out / name).unlink(missing_ok=True)
    demos = []
    for name in moves:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging / name, out / name)
        if "/" not in name:
            demos.append(out / name)
    return demos


def _previous_files(out: Path) -> list[str]:
    """The files a previous run's demos.json lists (none when it is absent or unreadable)."""
    try:
        previous = json.loads((out / SUMMARY).read_text())
        names = list(previous["files"]) + [f["file"] for f in previous["failures"] if f.get("file")]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return [name for name in names if isinstance(name, str) and ".." not in name and not name.startswith("/")]


def _summary(run: dict, kept: list[dict], n: int, attempts: int, complete: bool, interrupted: bool,
             wall_s: float) -> dict:  # fmt: skip
    fields = ("region", "seed", "steps", "time", "frames", "invalid_frames", "wall_s")
    wins = [r for r in kept if r["status"] == "success"]
    failures = [r for r in kept if r["status"] != "success"]
    return {
        "format": FORMAT,
        "version": VERSION,
        **run,
        "n_requested": n,
        "n_success": len(wins),
        "n_failures": len(failures),
        "n_errors": sum(r["status"] == "error" for r in failures),
        "n_episodes": len(kept),
        "max_attempts": attempts,
        "complete": complete,
        "interrupted": interrupted,
        "frames": int(sum(r.get("frames") or 0 for r in wins)),
        "files": [r["file"] for r in wins],
        "episodes": [{"episode": r["index"], "file": r["file"], **{k: r.get(k) for k in fields}} for r in wins],
        "failures": [
            {
                "episode": r["index"],
                "status": r["status"],
                "reason": r["reason"],
                **{k: r.get(k) for k in fields},
                **({"file": r["file"]} if r.get("file") else {}),
            }
            for r in failures
        ],  # fmt: skip
        "wall_s": wall_s,
    }


def summary_line(summary: dict) -> str:
    s = summary
    return (f"demos: {s['n_success']} of {s['n_requested']} {s['task']} demonstrations ({s['embodiment']}, "
            f"{s['labels']} labels) in {s['n_episodes']} episodes, {s['n_failures']} failed "
            f"({s['n_errors']} errors), {s['frames']} frames")  # fmt: skip


# ------------------------------------------------------------------------------------------------ the command

OBJECTS_HELP = "seen, or unseen: the unseen_objects variant (grasp_single and grasp_multi have it)"
ENV_HELP = "default, or shifted: the unseen_env variant (every task has it)"


def demos_command(
    embodiment: Annotated[str, typer.Option(help="mano (the human hand), dexh13 or gripper")],
    task: Annotated[str, typer.Option(help="the task (advdex_eval.tasks.TASKS, e.g. grasp_single)")],
    n: Annotated[int, typer.Option("-n", help="successful demonstrations to write")],
    out: Annotated[Path, typer.Option(help="directory of the .npz files and demos.json")],
    objects: Annotated[str, typer.Option(help=OBJECTS_HELP)] = "seen",
    env: Annotated[str, typer.Option(help=ENV_HELP)] = "default",
    labels: Annotated[str, typer.Option(help="glove (exact) or video (degraded; mano only)")] = "glove",
    seed: Annotated[int, typer.Option(help="seed of the episodes' initial states (and the label noise)")] = 0,
    policy: Annotated[str, typer.Option(help="scripted, replay:STORE, random or a checkpoint directory")] = "scripted",
    image_size: Annotated[int, typer.Option(min=8, help="camera image side (pixels)")] = 96,
    control_hz: Annotated[float, typer.Option(min=0.1, help="control and recording rate (physics at 500 Hz)")] = 10.0,
    replan: Annotated[int, typer.Option(min=1, help="chunk steps executed before the policy replans")] = 8,
    workers: Annotated[int, typer.Option(min=0, help="worker processes (0: in this process, for debugging)")] = 1,
    max_attempts: Annotated[int | None, typer.Option(help="episodes to try at most [3 N]")] = None,
    perturb: Annotated[
        float,
        typer.Option(
            min=0, help="execute with a drifting offset of this scale, record the clean commands (DART; 0: clean)"
        ),
    ] = 0.0,
    keep_failures: Annotated[bool, typer.Option(help="also write failed episodes, under failures/")] = False,
    trial_timeout: Annotated[
        float, typer.Option(min=1, help="seconds before an episode's worker counts as hung")
    ] = 600,
    time_limit: Annotated[
        float | None, typer.Option(min=0.01, hidden=True, help="shorten the task's limit (tests)")
    ] = None,
    overwrite: Annotated[bool, typer.Option(help="replace an existing run in --out")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress on stderr")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary JSON instead of the files' paths")] = False,
) -> None:
    """Record simulated demonstrations: one native .npz per successful episode (MANO for the human hand, qpos for
    the robots) that jaas-map reads; stdout gets their paths."""
    from advdex_common.cli import EXIT_FAILED, EXIT_INTERRUPTED, emit, fail

    outcome = record_demos(embodiment=embodiment, task=task, n=n, out=out, objects=objects, env=env, labels=labels,
                           seed=seed, policy=policy, image_size=image_size, control_hz=control_hz, replan=replan,
                           workers=workers, max_attempts=max_attempts, perturb=perturb, keep_failures=keep_failures,
                           time_limit_s=time_limit, trial_timeout=trial_timeout, overwrite=overwrite,
                           quiet=quiet)  # fmt: skip
    summary = outcome.summary
    note(f"{summary_line(summary)} -> {out}", quiet=quiet)
    if outcome.interrupted:
        note(f"interrupted: {summary['n_success']} demonstrations written to {out}")
        raise typer.Exit(EXIT_INTERRUPTED)
    if as_json:
        print(json.dumps(summary), flush=True)
    if not outcome.complete:
        reasons = sorted({f["reason"] or f["status"] for f in summary["failures"]})[:3]
        fail(f"only {summary['n_success']} of {n} {task} demonstrations succeeded in {summary['n_episodes']} episodes "
             f"(--max-attempts {summary['max_attempts']}); failures: {'; '.join(reasons)}; the {summary['n_success']} "
             f"files and {SUMMARY} are in {out}")  # fmt: skip
        raise typer.Exit(EXIT_FAILED)
    if not as_json:
        for path in outcome.files:
            emit(str(path))
