"""Does a trained policy do its job? The learning benchmark of docs/policy.md ("Learning benchmark"), through the
installed CLIs exactly as a user runs them:

1. demonstrations: 40 scripted DexH13 demos of each task at 48 px (seed 0) and 10 held-out ones (seed 1),
   converted by jaas-map; the replay ceiling of the training store (``advdex-eval replay``);
2. ``advdex-train STORE --steps 3000 --batch 32 --set policy.image_size=48`` (the default recipe, plus the
   variant's head or objective), timed;
3. open loop: ``advdex-eval predict`` on the training and the held-out store, scored by ``hand-metrics`` beside
   its hold-still baseline (targets: wrist and finger errors over the chunk <= 0.5x hold-still on training
   demos, <= 0.8x on held-out ones);
4. closed loop: the 20-trial protocol of each task with the DexH13 (target >= 60% on grasp_single; >= 40% for the
   multi-task policy), beside the scripted planner's rate on the same trials.

Every stage is a file under ``--work`` and is skipped when it exists, so a killed run resumes where it stopped.
Prints one JSON line per variant. About 35 minutes a variant on this project's 2-core CPU (most of it training).

    uv run python bench/bench_learning.py                         # the default policy on grasp_single
    uv run python bench/bench_learning.py --variant causal --variant flow
    uv run python bench/bench_learning.py --tasks seen --variant multitask

**The learning curve** (``--demos N ...``): each learner trained on N demonstrations (seed 0) under one budget
rule, ``--epochs`` passes over the store's frames (steps = ceil(epochs x frames / batch), batch 64), scored open
loop on ``--held-out`` demos of seed 1 and closed loop on the protocol's first ``--trials`` trials at ``--replan``.
Learners: ``default`` (the product's recipe through advdex-train), and the references of
bench/reference_learners.py, ``regression`` (the default backbone with a deterministic head) and ``oracle-mlp``
(the scene's facts in the state, no image); ``hold`` and ``scripted`` are scored on the same trials. Every stage
is a file; the runs are merged into ``--curve`` (bench/results/learning_curve.json) by (learner, task, demos,
demo_seed, replan), and ``--plot`` draws docs/img/learning_curve.png from it.

    uv run python bench/bench_learning.py --demos 40 100 200 --learner default regression oracle-mlp --plot
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

SEEN = ("grasp_single", "grasp_multi", "pour_water", "push_cube", "stack_bottle")
VARIANTS = {  # name -> extra advdex-train arguments
    "default": [],
    "causal": ["--set", "policy.action_head=causal"],
    "flow": ["--set", "policy.objective=flow"],
    "eps": ["--set", "policy.prediction=eps"],
}
TARGETS = {"train_ratio": 0.5, "held_ratio": 0.8, "success": 0.6, "multitask_success": 0.4}
# the hand-metrics figures the targets are set on (wrist over the chunk, finger joints) and the wrist at t+1
FIGURES = ("mwte_mm", "joint_angle_err_rad", "mwte_step1_mm")
RATIOS = FIGURES[:2]


def sh(command: str, log: Path) -> str:
    """Run a command line as a user types it; its stdout (stderr goes to ``log``)."""
    with open(log, "a") as err:
        return subprocess.run(
            ["bash", "-o", "pipefail", "-c", command], stdout=subprocess.PIPE, stderr=err, text=True, check=True
        ).stdout


def stage(target: Path, command: str, log: Path) -> Path:
    """``command`` unless ``target`` exists (the stage is done)."""
    if not target.exists():
        sh(command, log)
    return target


def demos(work: Path, task: str, n: int, seed: int, log: Path) -> Path:
    store = work / f"{task}-seed{seed}-{n}.jaas.zarr"
    folder = work / f"demos-{task}-seed{seed}-{n}"
    return stage(
        store,
        f"advdex-eval demos --embodiment dexh13 --task {task} -n {n} --seed {seed} --image-size 48 "
        f"--workers 2 --out {folder} --overwrite --quiet | jaas-map --from dexh13 --out {store} "
        "--overwrite --quiet",
        log,
    )


def merged(work: Path, stores: list[Path], name: str, log: Path) -> Path:
    if len(stores) == 1:
        return stores[0]
    out = work / name
    return stage(out, f"jaas-map merge {' '.join(map(str, stores))} --out {out}", log)


def summary(results: Path) -> dict:
    return json.loads((results / "summary.json").read_text())


def open_loop(work: Path, checkpoint: Path, store: Path, name: str, log: Path) -> dict:
    """hand-metrics' figures of the checkpoint's chunks at every 5th frame of ``store`` and of holding still."""
    predictions = stage(
        work / f"{name}.pred.zarr",
        f"advdex-eval predict --ckpt {checkpoint} {store} --every 5 --out {work / f'{name}.pred.zarr'} --quiet",
        log,
    )
    report = json.loads(sh(f"hand-metrics {predictions} --json --bootstrap 0 --overwrite --quiet", log))
    return {
        key: {"model": report[key], "hold_still": report["baseline"][key], "ratio": report["ratio_to_baseline"][key]}
        for key in FIGURES
    }


def closed_loop(work: Path, policy: str, tasks: list[str], name: str, log: Path) -> dict:
    out = work / f"trials-{name}"
    stage(
        out / "summary.json",
        f"advdex-eval trials --policy {policy} --tasks {','.join(tasks)} --embodiment dexh13 "
        f"--image-size 48 --workers 2 --out {out} --overwrite --quiet",
        log,
    )
    return {task: s["success_rate"] for task, s in summary(out)["tasks"].items()}


def run_variant(work: Path, variant: str, tasks: list[str], steps: int, log: Path) -> dict:
    train = merged(work, [demos(work, t, 40, 0, log) for t in tasks], "train-mix.jaas.zarr", log)
    held = merged(work, [demos(work, t, 10, 1, log) for t in tasks], "held-mix.jaas.zarr", log)
    replay = work / "replay-train"
    stage(replay / "summary.json", f"advdex-eval replay {train} --workers 2 --out {replay} --overwrite --quiet", log)
    checkpoint = work / f"ckpt-{variant}"
    extra = " ".join(VARIANTS["default" if variant == "multitask" else variant])
    start = time.time()
    trained = (checkpoint / "MANIFEST.json").exists()
    stage(
        checkpoint / "MANIFEST.json",
        f"advdex-train {train} --steps {steps} --batch 32 --set policy.image_size=48 "
        f"{extra} --out {checkpoint} --overwrite --quiet",
        log,
    )
    record = {
        "bench": "learning",
        "variant": variant,
        "tasks": tasks,
        "steps": steps,
        "train_wall_s": None if trained else round(time.time() - start, 1),
        "replay_ceiling": summary(replay)["overall"]["success_rate"],
        "open_loop_train": open_loop(work, checkpoint, train, f"{variant}-train", log),
        "open_loop_held": open_loop(work, checkpoint, held, f"{variant}-held", log),
        "success": closed_loop(work, str(checkpoint), tasks, variant, log),
        "scripted_success": closed_loop(work, "scripted", tasks, "scripted", log),
        "hold_still_success": closed_loop(work, "hold", tasks, "hold", log),
    }
    record["targets"] = checks(record, multitask=len(tasks) > 1)
    return record


def checks(record: dict, multitask: bool) -> dict:
    """Each target of the issue, met or not, from the measured figures."""
    out = {}
    for split, limit in (("train", TARGETS["train_ratio"]), ("held", TARGETS["held_ratio"])):
        for key in RATIOS:
            out[f"{split}_{key}_ratio<={limit}"] = record[f"open_loop_{split}"][key]["ratio"] <= limit
    rates = record["success"].values()
    if multitask:
        out[f"mean_success>={TARGETS['multitask_success']}"] = sum(rates) / len(rates) >= TARGETS["multitask_success"]
    else:
        out[f"success>={TARGETS['success']}"] = min(rates) >= TARGETS["success"]
    return out


BENCH = Path(__file__).resolve().parent
LEARNERS = ("default", "regression", "oracle-mlp")
BASELINES = ("hold", "scripted")
CURVE_BATCH = 64


def store_frames(store: Path) -> int:
    from advdex_common.store import open_store

    with open_store(str(store)) as opened:
        return int(opened.episode_ends[-1])


def curve_open_loop(predictions: Path, log: Path) -> dict:
    report = json.loads(sh(f"hand-metrics {predictions} --json --bootstrap 0 --quiet", log))
    return {key: {"model": report[key], "hold_still": report["baseline"][key]} for key in FIGURES}


def curve_run(work: Path, learner: str, task: str, n: int, args, log: Path) -> dict:
    """Train ``learner`` on ``n`` demos, score it open loop on the held-out demos and closed loop: one run."""
    train = demos(work, task, n, 0, log)
    held = demos(work, task, args.held_out, 1, log)
    steps = max(1, math.ceil(args.epochs * store_frames(train) / CURVE_BATCH))
    tag = f"{learner}-{task}-n{n}"
    model = work / f"model-{tag}"
    reference = f"{sys.executable} {BENCH / 'reference_learners.py'}"
    if learner == "oracle-mlp":  # the scene's facts in the state, for training and the held-out windows
        oracle = f"{sys.executable} {BENCH / 'diag_closed_loop.py'} oracle-store --full"
        train = stage(work / f"oracle-{train.name}", f"{oracle} {train} {work / f'oracle-{train.name}'}", log)
        held = stage(work / f"oracle-{held.name}", f"{oracle} {held} {work / f'oracle-{held.name}'}", log)
    train_args = ["--steps", str(steps), "--batch", str(CURVE_BATCH), "--set", "policy.image_size=48"]
    marker = model / ("MANIFEST.json" if learner == "default" else "config.json")
    start, trained = time.time(), marker.exists()
    if learner == "default":
        command = f"advdex-train {train} {' '.join(train_args)} --out {model} --overwrite --quiet"
    else:
        command = f"{reference} train {learner} {train} {model} --steps {steps} --batch {CURVE_BATCH}"
    stage(marker, command, log)
    wall = None if trained else round(time.time() - start, 1)
    pred = work / f"pred-{tag}.zarr"
    if learner == "default":
        predict = f"advdex-eval predict --ckpt {model} {held} --every 5 --out {pred} --overwrite --quiet"
    else:
        predict = f"{reference} predict {model} {held} {pred} --every 5"
    stage(pred, predict, log)
    trials = work / f"trials-{tag}-r{args.replan}.json"
    if learner == "default":
        folder = work / f"trials-{tag}-r{args.replan}"
        stage(folder / "summary.json", trials_command(str(model), task, args, folder), log)
        summary_ = summary(folder)["tasks"][task]
        result = {"successes": summary_["n_success"], "trials": summary_["n_trials"]}
    else:
        stage(
            trials,
            f"{reference} trials {model} --task {task} --trials {args.trials} --replan {args.replan}"
            f"{limit_option(args)} --json {trials}",
            log,
        )
        result = {k: json.loads(trials.read_text())[k] for k in ("successes", "trials")}
    return {
        "learner": learner,
        "task": task,
        "demos": n,
        "demo_seed": 0,
        "train_args": train_args if learner == "default" else ["(bench/reference_learners.py)", *train_args[:4]],
        "replan": args.replan,
        "steps": steps,
        "batch": CURVE_BATCH,
        "epochs": args.epochs,
        "wall_s": wall,
        "open_loop": curve_open_loop(pred, log),
        **result,
    }


def limit_option(args) -> str:
    return f" --time-limit {args.time_limit}" if args.time_limit else ""


def trials_command(policy: str, task: str, args, folder: Path) -> str:
    return (
        f"advdex-eval trials --policy {policy} --tasks {task} --embodiment dexh13 --image-size 48 "
        f"--trials {args.trials} --replan {args.replan} --workers 2{limit_option(args)} --out {folder} "
        "--overwrite --quiet"
    )


def baseline_run(work: Path, policy: str, task: str, args, log: Path) -> dict:
    folder = work / f"trials-{policy}-{task}-r{args.replan}"
    stage(folder / "summary.json", trials_command(policy, task, args, folder), log)
    result = summary(folder)["tasks"][task]
    return {
        "learner": policy,
        "task": task,
        "demos": None,
        "demo_seed": None,
        "train_args": [],
        "replan": args.replan,
        "steps": 0,
        "batch": None,
        "wall_s": None,
        "open_loop": None,
        "successes": result["n_success"],
        "trials": result["n_trials"],
    }


def merge_runs(path: Path, runs: list[dict]) -> None:
    """Add ``runs`` to the curve file, replacing runs of the same (learner, task, demos, demo_seed, replan)."""

    def key(run: dict) -> tuple:
        return tuple(run[k] for k in ("learner", "task", "demos", "demo_seed", "replan"))

    old = json.loads(path.read_text())["runs"] if path.exists() else []
    new = {key(r) for r in runs}
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.processor() or platform.platform()}",
        "command": " ".join(sys.argv),
        "runs": [r for r in old if key(r) not in new] + runs,
    }
    path.write_text(json.dumps(record, indent=1) + "\n")


def plot_curve(path: Path, image: Path) -> None:
    """Success against demos, one line per learner, the baselines as horizontal lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = json.loads(path.read_text())["runs"]
    figure, axes = plt.subplots(figsize=(6, 4))
    for learner in LEARNERS:
        points = sorted((r["demos"], r["successes"] / r["trials"]) for r in runs if r["learner"] == learner)
        if points:
            axes.plot(*zip(*points, strict=True), marker="o", label=learner)
    for policy, style in zip(BASELINES, (":", "--"), strict=True):
        rates = [r["successes"] / r["trials"] for r in runs if r["learner"] == policy]
        if rates:
            axes.axhline(rates[0], linestyle=style, color="grey", label=policy)
    axes.set(xscale="log", xlabel="demonstrations", ylabel="closed-loop success", ylim=(-0.02, 1.02))
    axes.legend()
    image.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(image, dpi=120, bbox_inches="tight")


def curve_table(path: Path) -> str:
    """The curve file as the Markdown table of docs/policy.md: one row per run, baselines first."""
    runs = json.loads(path.read_text())["runs"]
    order = {name: k for k, name in enumerate((*BASELINES, *LEARNERS))}
    rows = [
        "| learner | demos | replan | samples seen (steps x batch) | train wall s | held-out wrist over the chunk, mm "
        "(hold still) | fingers, rad (hold still) | closed loop |",
        "|---|--:|--:|--:|--:|--:|--:|--:|",
    ]
    for r in sorted(runs, key=lambda r: (order.get(r["learner"], 99), r["demos"] or 0, r["replan"])):
        loop = r["open_loop"]
        wrist = f"{loop['mwte_mm']['model']:.0f} ({loop['mwte_mm']['hold_still']:.0f})" if loop else ""
        fingers = (
            loop and f"{loop['joint_angle_err_rad']['model']:.3f} ({loop['joint_angle_err_rad']['hold_still']:.3f})"
        )
        samples = f"{r['steps'] * r['batch']:,}" if r["batch"] else ""
        rows.append(
            f"| {r['learner']} | {r['demos'] or ''} | {r['replan']} | {samples} | {r['wall_s'] or ''} | {wrist} | "
            f"{fingers or ''} | {r['successes']}/{r['trials']} |"
        )
    return "\n".join(rows)


def head_commit() -> str:
    return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=BENCH).stdout.strip()


def curve(args) -> None:
    """Every run records the commit it ran at: a curve spans sessions, and the simulator changes between them."""
    commit = head_commit()
    work = args.work / "curve"
    work.mkdir(parents=True, exist_ok=True)
    log = work / "log.txt"
    baselines = [baseline_run(work, policy, args.task, args, log) for policy in BASELINES]
    merge_runs(args.curve, [{**run, "commit": commit} for run in baselines])
    for n in args.demos:
        for learner in args.learner or ["default"]:
            run = {**curve_run(work, learner, args.task, n, args, log), "commit": commit}
            merge_runs(args.curve, [run])  # each run as it ends: a session cut short keeps what it finished
            print(json.dumps(run), flush=True)
    if args.plot:
        plot_curve(args.curve, args.plot_out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--work", type=Path, default=Path("bench/out/learning"), help="stages' directory")
    parser.add_argument("--variant", action="append", choices=[*VARIANTS, "multitask"], help="repeatable")
    parser.add_argument("--tasks", default="grasp_single", help="grasp_single, seen, or comma-separated")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--demos", type=int, nargs="+", help="the learning curve at these numbers of demos")
    parser.add_argument("--learner", action="append", choices=LEARNERS, help="the curve's learners (repeatable)")
    parser.add_argument("--task", default="grasp_single", help="the curve's task")
    parser.add_argument("--epochs", type=float, default=25.0, help="the curve's budget: passes over the frames")
    parser.add_argument("--held-out", type=int, default=20, help="the curve's held-out demos (seed 1)")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--replan", type=int, default=16)
    parser.add_argument("--time-limit", type=float, help="seconds per trial, shorter than the task's (tests)")
    parser.add_argument("--curve", type=Path, default=BENCH / "results" / "learning_curve.json")
    parser.add_argument("--plot", action="store_true", help="draw --plot-out from --curve")
    parser.add_argument("--plot-out", type=Path, default=BENCH.parent / "docs" / "img" / "learning_curve.png")
    parser.add_argument("--table", action="store_true", help="print --curve as a Markdown table and stop")
    args = parser.parse_args()
    if args.table:
        print(curve_table(args.curve))
        return
    if args.plot and not args.demos:
        plot_curve(args.curve, args.plot_out)
        return
    if args.demos:
        os.environ.setdefault("MUJOCO_GL", "egl")
        curve(args)
        return
    tasks = list(SEEN) if args.tasks == "seen" else args.tasks.split(",")
    args.work.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("MUJOCO_GL", "egl")
    for variant in args.variant or ["default"]:
        work = args.work / ("-".join(tasks) if len(tasks) < 3 else f"{len(tasks)}tasks")
        work.mkdir(exist_ok=True)
        print(json.dumps(run_variant(work, variant, tasks, args.steps, work / "log.txt")), flush=True)


if __name__ == "__main__":
    main()
