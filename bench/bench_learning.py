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
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--work", type=Path, default=Path("bench/out/learning"), help="stages' directory")
    parser.add_argument("--variant", action="append", choices=[*VARIANTS, "multitask"], help="repeatable")
    parser.add_argument("--tasks", default="grasp_single", help="grasp_single, seen, or comma-separated")
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    tasks = list(SEEN) if args.tasks == "seen" else args.tasks.split(",")
    args.work.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("MUJOCO_GL", "egl")
    for variant in args.variant or ["default"]:
        work = args.work / ("-".join(tasks) if len(tasks) < 3 else f"{len(tasks)}tasks")
        work.mkdir(exist_ok=True)
        print(json.dumps(run_variant(work, variant, tasks, args.steps, work / "log.txt")), flush=True)


if __name__ == "__main__":
    main()
