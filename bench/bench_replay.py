"""Replay ceilings: for every task and embodiment, N scripted demonstrations recorded by ``advdex-eval demos``,
converted by ``jaas-map`` and played back from their own initial states by ``advdex-eval replay``: the success
rate any policy that clones the store can at best reach (docs/advdex-eval.md, "Replay"). The robots' stores
replay their recorded commands (target >= 95% each); the human hand's (glove labels, no commands) replay its next
observed states, on the simulated human hand and on the DexH13 (the JAAS transfer ceiling), each with the grasp
margins of ``--margins`` (``auto``: replay's default, the margin for next states and none for commands;
docs/advdex-eval.md, "Grasp margin"). ``--finger-map`` picks how JAAS maps to and from the robot hands
(``fingertips`` or ``slots``; ``auto``: each tool's default, fingertips on the DexH13: docs/embodiments.md,
"One meaning of JAAS").

Every stage is a file under ``--work``, skipped when it exists (a killed run resumes). Prints one JSON line per
(task, recorded on, replayed on, margin). About 15 minutes for the 9 tasks with N = 10 on this project's 2-core
CPU. ``--seed`` picks other demonstrations (a margin is chosen on other seeds than the ones it is reported on).

    uv run python bench/bench_replay.py [--tasks all] [-n 10] [--runs robots|human|all] [--margins auto,0,0.2]
                                        [--seed 0] [--workers 2] [--work bench/out/replay]
                                        [--finger-map auto|fingertips|slots] [--on all|dexh13|gripper|mano]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
from pathlib import Path

TASKS = (
    "grasp_single",
    "grasp_multi",
    "pour_water",
    "push_cube",
    "stack_bottle",
    "box_doll",
    "press_button",
    "move_bottle",
    "tool_use",
)
RUNS = (
    ("dexh13", "dexh13", "dexh13"),
    ("gripper", "gripper", "gripper"),
    ("mano", "mano", "mano"),
    ("mano", "mano", "dexh13"),
)  # (demos --embodiment, jaas-map --from, replay --embodiment)
TARGET = 0.95  # the robots' stores, which replay commands


def sh(command: str, log: Path) -> None:
    with open(log, "a") as err:
        subprocess.run(["bash", "-o", "pipefail", "-c", command], stdout=subprocess.DEVNULL, stderr=err, check=True)


def ceiling(work: Path, task: str, recorded: str, source: str, replayed: str, margin: str, args, log: Path) -> dict:
    fingers = "" if args.finger_map == "auto" else f" --finger-map {args.finger_map}"
    stem = f"{task}-{recorded}" + (f"-seed{args.seed}" if args.seed else "")
    stem += "" if args.finger_map == "auto" or recorded == "mano" else f"-{args.finger_map}"
    store = work / f"{stem}.jaas.zarr"
    mapped = "" if source == "mano" else fingers  # MANO's joints are the canonical hand's: no finger map
    if not store.exists():
        sh(
            f"advdex-eval demos --embodiment {recorded} --task {task} -n {args.n} --seed {args.seed} --image-size 16 "
            f"--workers {args.workers} --out {work / f'demos-{stem}'} --overwrite --quiet | "
            f"jaas-map --from {source}{mapped} --out {store} --overwrite --quiet",
            log,
        )
    out = work / (f"replay-{stem}-on-{replayed}" + ("" if margin == "auto" else f"-margin{margin}"))
    out = out.with_name(out.name + ("" if args.finger_map == "auto" or replayed == "mano" else f"-{args.finger_map}"))
    option = ("" if margin == "auto" else f" --grasp-margin {margin}") + ("" if replayed == "mano" else fingers)
    if not (out / "summary.json").exists():
        sh(
            f"advdex-eval replay {store} --embodiment {replayed} --workers {args.workers}{option} --out {out} "
            "--overwrite --quiet",
            log,
        )
    summary = json.loads((out / "summary.json").read_text())
    overall = summary["overall"]
    record = {
        "bench": "replay_ceiling",
        "task": task,
        "recorded_on": recorded,
        "replayed_on": replayed,
        "actions": "next states" if source == "mano" else "commands",
        "seed": args.seed,
        "grasp_margin": summary["settings"]["grasp_margin"],
        "finger_map": summary["settings"]["finger_map"],
        "unreachable_frames": overall.get("unreachable_frames"),
        "n": overall["n_trials"],
        "success_rate": overall["success_rate"],
        "ci95": overall["ci95"],
    }
    if source != "mano":
        record["target_met"] = overall["success_rate"] >= TARGET
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--work", type=Path, default=Path("bench/out/replay"))
    parser.add_argument("--tasks", default="all", help="all, or comma-separated task names")
    parser.add_argument("-n", type=int, default=10, help="demonstrations per task and embodiment")
    parser.add_argument("--runs", choices=("robots", "human", "all"), default="all", help="which embodiments")
    parser.add_argument("--margins", default="auto", help="grasp margins (comma-separated rad, or auto)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the demonstrations")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of demos and replay")
    parser.add_argument("--finger-map", default="auto", choices=("auto", "fingertips", "slots"))
    parser.add_argument("--on", default="all", help="replay only on this embodiment (dexh13, gripper, mano) [all]")
    args = parser.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("MUJOCO_GL", "egl")
    for task in TASKS if args.tasks == "all" else args.tasks.split(","):
        for recorded, source, replayed in RUNS:
            if args.runs != "all" and (recorded == "mano") != (args.runs == "human"):
                continue
            if args.on not in ("all", replayed):
                continue
            for margin in args.margins.split(","):
                record = ceiling(args.work, task, recorded, source, replayed, margin, args, args.work / "log.txt")
                print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
