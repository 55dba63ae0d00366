"""The ``advdex-eval`` command: ``trials`` (task trials of a policy with success rates) and ``merge`` (shards of
one evaluation into its summary). See docs/advdex-eval.md."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from advdex_common.cli import EXIT_INTERRUPTED, emit, note, paths_from_args_or_stdin, run_cli, stderr
from advdex_common.errors import InputError
from advdex_eval.demos import demos_command
from advdex_eval.predict import predict_command
from advdex_eval.replay import replay_command

EMBODIMENTS = ("dexh13", "mano", "gripper")
FINGER_MAP_HELP = (
    "how JAAS maps to the hand: fingertips (the canonical hand's fingertips, retargeted) or slots (the direct "
    "slot map) [fingertips on the DexH13, slots on the others; the scripted planner's own: slots]"
)
GRASP_MARGIN_HELP = (
    "JAAS rad a finger touching an object closes past the policy's command (for a policy cloned "
    "from observed states, as human data are; replay's default for them)"
)

app = typer.Typer(
    add_completion=False,
    pretty_exceptions_enable=False,
    no_args_is_help=True,
    help="MuJoCo task trials of a policy (DexH13, human hand, gripper) with success rates and Wilson intervals.",
)


def _policy_text(policy: str) -> str:
    """``-``: one checkpoint directory from stdin (as advdex-train prints it)."""
    if policy != "-":
        return policy
    paths = paths_from_args_or_stdin(["-"])
    if len(paths) != 1:
        raise InputError(f"--policy -: expected one checkpoint directory on stdin, got {len(paths)} lines")
    return paths[0]


def _default_out(label: str, embodiment: str, seed: int, shard: str | None) -> Path:
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(label.rstrip("/")).name.replace(":", "-")) or "policy"
    part = f"-shard{shard.replace('/', 'of')}" if shard else ""
    return Path("eval") / f"{stem}-{embodiment}-seed{seed}{part}"


def report(summary: dict, path: Path, *, as_json: bool, markdown: Path | None, quiet: bool) -> None:
    from advdex_common.files import write_text
    from advdex_eval.runner.results import markdown_table, rich_table

    if markdown is not None:
        write_text(markdown, markdown_table(summary))
    if not quiet:
        console = stderr if stderr.is_terminal else Console(stderr=True, width=160)
        console.print(rich_table(summary))
    unreachable = summary["overall"].get("unreachable_frames")
    if unreachable:  # the fingertip map ran its nearest pose instead (docs/embodiments.md, "One meaning of JAAS")
        from advdex_retarget import REACH_TOLERANCE

        reach = f"{REACH_TOLERANCE * 1000:g} mm"
        note(f"{unreachable} executed frames the hand could not reach within {reach} of the fingertips", quiet=quiet)
    if as_json:
        print(json.dumps(summary), flush=True)
    else:
        emit(str(path))


@app.command()
def trials(
    policy: Annotated[str, typer.Option(help="random, replay:STORE, a checkpoint directory, or - (one on stdin)")],
    tasks: Annotated[str, typer.Option(help="task names (comma-separated) or a group: seen, human, all")] = "all",
    embodiment: Annotated[str, typer.Option(help="dexh13, mano (the human hand) or gripper")] = "dexh13",
    variant: Annotated[str, typer.Option(help="scene variant (advdex_eval.tasks.VARIANTS)")] = "default",
    n_trials: Annotated[int | None, typer.Option("--trials", help="the first N of each task's 20 trials")] = None,
    seed: Annotated[int, typer.Option(help="seed of the trials' initial configurations")] = 0,
    workers: Annotated[int, typer.Option(min=0, help="worker processes (0: in this process)")] = 1,
    shard: Annotated[str | None, typer.Option(help="I/N: run every N-th trial starting at I (0-based)")] = None,
    control_hz: Annotated[float, typer.Option(min=0.1, help="control rate (physics runs at 500 Hz)")] = 10.0,
    replan: Annotated[int, typer.Option(min=1, help="chunk steps executed before the policy replans")] = 8,
    grasp_margin: Annotated[float, typer.Option(min=0, metavar="RAD", help=GRASP_MARGIN_HELP)] = 0.0,
    finger_map: Annotated[str | None, typer.Option(help=FINGER_MAP_HELP)] = None,
    image_size: Annotated[int, typer.Option(min=8, help="camera image side the policy sees (pixels)")] = 96,
    video: Annotated[int, typer.Option(min=0, help="write the first N trials of each task as MP4 (GIF)")] = 0,
    video_size: Annotated[int, typer.Option(min=16, help="video frame side (pixels)")] = 256,
    out: Annotated[Path | None, typer.Option(help="results directory [eval/<policy>-<embodiment>-seed<S>]")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary JSON instead of its path")] = False,
    markdown: Annotated[Path | None, typer.Option(help="also write the table as Markdown here")] = None,
    trial_timeout: Annotated[float, typer.Option(min=1, help="seconds before a trial's worker counts as hung")] = 600,
    time_limit: Annotated[
        float | None, typer.Option(min=0.01, hidden=True, help="shorten every task's limit (tests)")
    ] = None,
    overwrite: Annotated[bool, typer.Option(help="replace existing results")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress or table on stderr")] = False,
) -> None:
    """Run each task's trials (4 workspace regions x 5 seeded configurations) and report success rates."""
    from advdex_common.files import check_new
    from advdex_eval import tasks as task_registry
    from advdex_eval.runner.plan import build_plan, parse_shard, select_tasks
    from advdex_eval.runner.plan import shard as take_shard
    from advdex_eval.runner.registry import PolicyContext, resolve_policy, run_mapping
    from advdex_eval.runner.run import evaluate
    from advdex_eval.runner.workers import WorkerConfig, worker_threads
    from advdex_eval.sim.rates import PHYSICS_HZ, check_control_hz

    if embodiment not in EMBODIMENTS:
        raise InputError(f"unknown embodiment {embodiment!r}; expected one of {', '.join(EMBODIMENTS)}")
    check_control_hz(control_hz)
    if variant not in task_registry.VARIANTS:
        raise InputError(f"unknown variant {variant!r}; expected one of {', '.join(task_registry.VARIANTS)}")
    groups = {"seen": task_registry.SEEN_TASKS, "human": task_registry.HUMAN_ONLY_TASKS, "all": task_registry.TASKS}
    names = select_tasks(tasks, list(task_registry.TASKS), groups)
    spec = resolve_policy(_policy_text(policy))
    mapping = run_mapping(spec, embodiment, finger_map)
    plan = build_plan(names, n_trials, lambda t: task_registry.protocol(t, seed=seed, variant=variant))
    i, n = parse_shard(shard)
    mine = take_shard(plan, i, n)
    shard = f"{i}/{n}" if shard else None
    out = out or _default_out(spec.label, embodiment, seed, shard)
    if markdown is not None:
        check_new(markdown, overwrite)
    settings = {
        "control_hz": control_hz,
        "physics_hz": PHYSICS_HZ,
        "replan": replan,
        "image_size": image_size,
        "time_limit_s": time_limit,
        "grasp_margin": grasp_margin,
        "finger_map": mapping,
    }
    run = {
        "policy": spec.label,
        "seed": seed,
        "embodiment": embodiment,
        "variant": variant,
        "trials_per_task": len(plan) // len(names),
        "settings": settings,
    }
    context = PolicyContext(embodiment, tuple(names), control_hz, seed)
    config = WorkerConfig(
        spec,
        context,
        embodiment=embodiment,
        variant=variant,
        image_size=image_size,
        control_hz=control_hz,
        physics_hz=PHYSICS_HZ,
        replan=replan,
        time_limit_s=time_limit,
        grasp_margin=grasp_margin,
        mapping=mapping,
        video=video,
        video_size=video_size,
        threads=worker_threads(max(1, workers)),
    )
    note(
        f"{len(mine)} trials ({len(names)} tasks{f', shard {shard}' if shard else ''}) of {spec.label} on "
        f"{embodiment} (finger map {mapping}), {workers} worker(s) -> {out}",
        quiet=quiet,
    )
    outcome = evaluate(
        mine,
        run,
        names,
        config,
        out,
        workers=workers,
        timeout_s=trial_timeout,
        plan_size=len(plan),
        shard=shard,
        overwrite=overwrite,
        quiet=quiet,
    )
    if outcome.interrupted:
        note(f"interrupted: {outcome.summary['n_done']} of {len(mine)} trials written to {outcome.path}")
        raise typer.Exit(EXIT_INTERRUPTED)
    report(outcome.summary, outcome.path, as_json=as_json, markdown=markdown, quiet=quiet)


@app.command()
def merge(
    out: Annotated[Path, typer.Option(help="the merged results directory")],
    results: Annotated[list[str] | None, typer.Argument(help="result directories or summary.json files; stdin")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary JSON instead of its path")] = False,
    markdown: Annotated[Path | None, typer.Option(help="also write the table as Markdown here")] = None,
    overwrite: Annotated[bool, typer.Option(help="replace existing results")] = False,
    quiet: Annotated[bool, typer.Option(help="no table or warnings on stderr")] = False,
) -> None:
    """Combine the shards of one evaluation (``trials --shard I/N``) into one trials.jsonl and summary."""
    from advdex_eval.runner import results as r

    for path in (out / r.TRIALS, out / r.SUMMARY, *([markdown] if markdown else [])):
        r.check_new(path, overwrite)
    summary, rows, warnings = r.merge(paths_from_args_or_stdin(results), out)
    out.mkdir(parents=True, exist_ok=True)
    r.write_text(out / r.TRIALS, r.jsonl(rows))
    path = r.write_text(out / r.SUMMARY, json.dumps(summary, indent=2) + "\n")
    for warning in warnings:
        note(warning, quiet=quiet)
    report(summary, path, as_json=as_json, markdown=markdown, quiet=quiet)


app.command("predict")(predict_command)  # advdex_eval/predict.py: a checkpoint's chunks over a store


app.command("demos")(demos_command)  # advdex_eval/demos.py: simulated demonstrations -> native .npz


app.command("replay")(replay_command)  # advdex_eval/replay.py: a store's actions from its own initial states


def main() -> None:
    run_cli(app)
