"""Start-up time of the tools that load no model: ``jaas-map --help``, ``hand-metrics --help`` and ``jaas-map
inspect`` of a small store (2 example MANO episodes of 40 frames), each a fresh process.

Prints one JSON line per command: the median wall-clock seconds of --runs runs after one warm-up run, against
the targets (--help under 0.5 s, inspect under 1 s). With ``--reference DIR`` (another checkout with its own
``.venv``, e.g. before a change) the same commands of DIR's environment run in the same loop, alternating with
this tree's so that both see the same machine load, and each line gives both medians and their ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS_S = {"jaas-map --help": 0.5, "hand-metrics --help": 0.5, "jaas-map inspect": 1.0}


def command_lines(bin_dir: Path, store: Path) -> dict[str, list[str]]:
    return {
        "jaas-map --help": [str(bin_dir / "jaas-map"), "--help"],
        "hand-metrics --help": [str(bin_dir / "hand-metrics"), "--help"],
        "jaas-map inspect": [str(bin_dir / "jaas-map"), "inspect", str(store)],
    }


def seconds(argv: list[str]) -> float:
    """Wall-clock seconds of one run of ``argv``, which must succeed."""
    start = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def small_store(bin_dir: Path, work: Path) -> Path:
    """A 2-episode store converted from jaas-map's own example MANO files."""
    subprocess.run(
        [str(bin_dir / "jaas-map"), "example", "mano", "--out", str(work), "-n", "2", "--frames", "40"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    store = work / "small.jaas.zarr"
    inputs = sorted(str(path) for path in work.glob("*.npz"))
    subprocess.run(
        [str(bin_dir / "jaas-map"), "convert", "--from", "mano", *inputs, "--out", str(store), "--quiet"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return store


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reference", type=Path, help="another checkout whose .venv/bin tools run side by side")
    parser.add_argument("--runs", type=int, default=7, help="timed runs per command and tree")
    args = parser.parse_args()
    trees = {"current": Path(sys.prefix) / "bin"}
    if args.reference is not None:
        trees["reference"] = args.reference.resolve() / ".venv" / "bin"
    with tempfile.TemporaryDirectory() as tmp:
        store = small_store(trees["current"], Path(tmp))
        commands = {tree: command_lines(bin_dir, store) for tree, bin_dir in trees.items()}
        for name, target in TARGETS_S.items():
            runs = {tree: [] for tree in trees}
            for tree in trees:
                seconds(commands[tree][name])  # warm-up: the page cache, and .pyc files written where missing
            for k in range(args.runs):
                for tree in list(trees)[:: 1 if k % 2 == 0 else -1]:
                    runs[tree].append(seconds(commands[tree][name]))
            medians = {tree: round(statistics.median(times), 3) for tree, times in runs.items()}
            record = {
                "bench": "startup",
                "command": name,
                "runs": args.runs,
                "median_s": medians["current"],
                "target_s": target,
                "target_met": medians["current"] < target,
            }
            if "reference" in medians:
                record |= {
                    "reference": str(args.reference),
                    "reference_median_s": medians["reference"],
                    "ratio": round(medians["current"] / medians["reference"], 3),
                }
            print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
