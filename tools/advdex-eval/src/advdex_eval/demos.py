"""Simulated demonstrations: ``advdex-eval demos`` (docs/advdex-eval.md, "Demonstrations"): the command, its
vocabulary (``--embodiment``, ``--objects``, ``--env``, ``--labels``) and the check of a request.

A policy (the scripted planner by default) runs TaskEnv episodes through the trial runner (``demo_run``); a
watcher (``demo_recorder.Recorder``) records every control step from the simulator, and each successful episode
becomes one native ``.npz`` that ``jaas-map`` reads.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from advdex_common.cli import note
from advdex_common.errors import InputError

# --objects / --env -> the task variant (docs/tasks.md, "Variants"); omnishare and hoi4d are the splits of the
# paper's Table 1 (novel object categories; a new environment, camera and hand appearance)
OBJECTS = {"seen": "default", "unseen": "unseen_objects", "omnishare": "omnishare_unseen"}
ENVS = {"default": "default", "shifted": "unseen_env", "hoi4d": "hoi4d"}
LABELS = ("glove", "video")
DOMAINS = {"mano": "human_glove", "dexh13": "dexh13", "gripper": "gripper"}
VIDEO_DOMAIN = "human_video"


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
        raise InputError(
            "no task variant has both unseen objects and the shifted environment; pick one of "
            "--objects unseen, --env shifted"
        )
    variant = OBJECTS[objects] if objects != "seen" else ENVS[env]
    if variant not in spec.variants:
        flag = f"--objects {objects}" if objects != "seen" else f"--env {env}"
        valid = [f"--objects {o}" for o, v in OBJECTS.items() if v in spec.variants and o != "seen"]
        valid += [f"--env {e}" for e, v in ENVS.items() if v in spec.variants and e != "default"]
        having = [name for name, t in _tasks().items() if variant in t.variants]
        raise InputError(
            f"task {task!r} has no {variant} variant ({flag}); it has {', '.join(valid) or 'none'}; "
            f"{flag} works for {', '.join(having)}"
        )
    return variant


def _tasks() -> dict:
    from advdex_eval.tasks import TASKS

    return TASKS


def check_request(
    embodiment: str, task: str, labels: str, objects: str, env: str, n: int, max_attempts: int | None, control_hz: float
) -> tuple[str, str, int]:
    """Validate the command line; (TaskEnv embodiment, variant, max attempts)."""
    from advdex_eval.sim import EMBODIMENTS as SIM_EMBODIMENTS
    from advdex_eval.sim.rates import check_control_hz
    from advdex_eval.tasks import get_task

    if embodiment not in SIM_EMBODIMENTS:
        raise InputError(f"unknown embodiment {embodiment!r}; expected one of {', '.join(SIM_EMBODIMENTS)}")
    get_task(task)
    if labels not in LABELS:
        raise InputError(f"unknown --labels {labels!r}; expected one of {', '.join(LABELS)}")
    if labels == "video" and embodiment != "mano":
        raise InputError(
            f"--labels video is for the human hand (mano) only (poses estimated from video); "
            f"--embodiment {embodiment} records its joint positions exactly"
        )
    variant = variant_for(task, objects, env)
    if n < 1:
        raise InputError(f"-n must be at least 1, got {n}")
    attempts = 3 * n if max_attempts is None else max_attempts
    if attempts < n:
        raise InputError(f"--max-attempts {attempts} is less than -n {n}")
    check_control_hz(control_hz)
    return embodiment, variant, attempts


# ------------------------------------------------------------------------------------------------ the command

OBJECTS_HELP = (
    "seen; unseen: the unseen_objects variant; omnishare: omnishare_unseen, novel categories "
    "(grasp_single and grasp_multi have it)"
)
ENV_HELP = "default; shifted: the unseen_env variant; hoi4d: the hoi4d variant (every task has it)"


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
    resume: Annotated[
        bool, typer.Option(help="continue a killed or interrupted run in --out from its finished episodes")
    ] = False,
    quiet: Annotated[bool, typer.Option(help="no progress on stderr")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary JSON instead of the files' paths")] = False,
) -> None:
    """Record simulated demonstrations: one native .npz per successful episode (MANO for the human hand, qpos for
    the robots) that jaas-map reads; stdout gets their paths."""
    from advdex_common.cli import EXIT_FAILED, EXIT_INTERRUPTED, emit, fail
    from advdex_eval.demo_run import SUMMARY, record_demos, summary_line

    outcome = record_demos(
        embodiment=embodiment,
        task=task,
        n=n,
        out=out,
        objects=objects,
        env=env,
        labels=labels,
        seed=seed,
        policy=policy,
        image_size=image_size,
        control_hz=control_hz,
        replan=replan,
        workers=workers,
        max_attempts=max_attempts,
        perturb=perturb,
        keep_failures=keep_failures,
        time_limit_s=time_limit,
        trial_timeout=trial_timeout,
        overwrite=overwrite,
        resume=resume,
        quiet=quiet,
    )
    summary = outcome.summary
    note(f"{summary_line(summary)} -> {out}", quiet=quiet)
    if outcome.interrupted:
        note(f"interrupted: {summary['n_success']} demonstrations written to {out}; --resume continues the run")
        raise typer.Exit(EXIT_INTERRUPTED)
    if as_json:
        print(json.dumps(summary), flush=True)
    if not outcome.complete:
        reasons = sorted({f["reason"] or f["status"] for f in summary["failures"]})[:3]
        fail(
            f"only {summary['n_success']} of {n} {task} demonstrations succeeded in {summary['n_episodes']} episodes "
            f"(--max-attempts {summary['max_attempts']}); failures: {'; '.join(reasons)}; the {summary['n_success']} "
            f"files and {SUMMARY} are in {out}"
        )
        raise typer.Exit(EXIT_FAILED)
    if not as_json:
        for path in outcome.files:
            emit(str(path))
