"""The long-running commands, started in the background by a bash script (so they inherit SIGINT ignored, as
``cmd &`` gives them), then sent SIGINT or SIGTERM once their workers run: each exits 130, its workers are gone
within 2 s of its exit, and nothing half-written is left beside its output (docs/conventions.md, "Bad inputs
and faults"). Tiny settings: the cost is the tools' start (importing torch), not the work."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from tests.advdex_train.conftest import FAST, TINY_SETS, make_store
from tests.process_tree import command_line, descendants, still_alive_after

from advdex_common.store import open_store, write_store
from advdex_common.store.origin import SimOrigin

# the command in the background of a script, as a user's script runs it; the test says when, and which signal
SCRIPT = """
"$@" >stdout.txt 2>stderr.txt &
pid=$!
echo $pid
read signal
kill -$signal $pid
wait $pid
echo "exit $?"
"""
ONE_THREAD = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
WORKERS_START_S = 300  # generous: the workers appear once the tool has imported torch, on a busy machine too
WORKERS_GONE_S = 2.0

needs_exe = pytest.mark.skipif(
    shutil.which("advdex-eval") is None or shutil.which("advdex-train") is None, reason="console scripts not installed"
)


@dataclasses.dataclass
class Interrupted:
    code: int
    stderr: str
    workers: set[int]  # every worker the command had while it ran
    left: set[int]  # those still alive WORKERS_GONE_S after it exited


def _workers(pid: int) -> set[int]:
    """The command's worker processes: its descendants but multiprocessing's resource tracker (it starts one
    for spawned workers; it ends when the command does, and is checked with them)."""
    return {p for p in descendants(pid) if "multiprocessing.resource_tracker" not in command_line(p)}


def interrupt(command: list[str], cwd: Path, signal_name: str, n_workers: int) -> Interrupted:
    """Run ``command`` in the background of a bash script, send it ``signal_name`` once ``n_workers`` workers
    run, and report its exit code and what became of its processes."""
    script = subprocess.Popen(
        ["bash", "-c", SCRIPT, "bash", *command],
        cwd=cwd,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=ONE_THREAD,
    )
    try:
        pid = int(script.stdout.readline())
        deadline, seen = time.monotonic() + WORKERS_START_S, set()
        while len(seen := seen | _workers(pid)) < n_workers:
            assert script.poll() is None and time.monotonic() < deadline, (
                f"{len(seen)} of {n_workers} workers started; stderr: {(cwd / 'stderr.txt').read_text()}"
            )
            time.sleep(0.02)
        script.stdin.write(f"{signal_name}\n")
        script.stdin.flush()
        while script.poll() is None:  # workers started after the signal count too
            seen |= _workers(pid) | descendants(pid)
            time.sleep(0.02)
        last = script.stdout.read().strip()
        assert last.startswith("exit "), last
        return Interrupted(
            int(last.split()[1]), (cwd / "stderr.txt").read_text(), seen, still_alive_after(seen, WORKERS_GONE_S)
        )
    finally:
        if script.poll() is None:
            script.kill()
            script.wait()


def hidden_files(*folders: Path) -> list[Path]:
    """Temporary siblings (``.<name>.tmp-*``, ``.<name>.old-*``, staging directories) left in ``folders``."""
    return [p for folder in folders if folder.is_dir() for p in folder.iterdir() if p.name.startswith(".")]


def check_results_marked_interrupted(out: Path) -> None:
    """trials / replay: summary.json says interrupted, and trials.jsonl holds exactly the trials it counts."""
    summary = json.loads((out / "summary.json").read_text())
    records = (out / "trials.jsonl").read_text().splitlines()
    assert summary["interrupted"] and not summary["complete"] and summary["n_done"] == len(records)


def check_demos_marked_interrupted(out: Path) -> None:
    """demos: demos.json says interrupted, lists only files that exist, and the partial run stays for --resume."""
    summary = json.loads((out / "demos.json").read_text())
    assert summary["interrupted"] and all((out / name).is_file() for name in summary["files"])
    assert (out / ".demos.partial" / "run.json").is_file()


def check_checkpoint_complete(out: Path) -> None:
    """advdex-train: the checkpoint saved after the interrupted step matches its MANIFEST.json, file by file
    (the live ``out.metrics.jsonl`` beside it stays for ``--resume``, by design)."""
    manifest = json.loads((out / "MANIFEST.json").read_text())
    assert "model.safetensors" in manifest["files"] and "training_state/state.json" in manifest["files"], manifest
    for name, entry in manifest["files"].items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == entry["sha256"], name


def replay_store(path: Path) -> str:
    """Two dexh13 episodes recorded as starting from simulated states of grasp_single (what replay needs)."""
    source = open_store(make_store(path.with_name("source.zarr"), "dexh13", episodes=2))
    origins = [str(SimOrigin("grasp_single", "default", region=e, seed=e)) for e in range(2)]
    episodes = [dataclasses.replace(source.episode(e), task="grasp_single", origin=o) for e, o in enumerate(origins)]
    return write_store(str(path), episodes, embodiment="dexh13", fps=10.0)


EVAL_SMALL = ["--image-size", "16", "--workers", "2", "--time-limit", "0.5", "--quiet"]
COMMANDS: dict[str, tuple[Callable[[Path], list[str]], int, Callable[[Path], None]]] = {
    # name: (the command line in a folder, its workers, the check of its output "out" in that folder)
    "trials": (
        lambda d: [
            "advdex-eval",
            "trials",
            "--policy",
            "random",
            "--tasks",
            "grasp_single",
            "--trials",
            "2",
            *EVAL_SMALL,
            "--out",
            "out",
        ],
        2,
        check_results_marked_interrupted,
    ),
    "demos": (
        lambda d: [
            "advdex-eval",
            "demos",
            "--embodiment",
            "dexh13",
            "--task",
            "grasp_single",
            "-n",
            "1",
            *EVAL_SMALL,
            "--out",
            "out",
        ],
        2,
        check_demos_marked_interrupted,
    ),
    "replay": (
        lambda d: [
            "advdex-eval",
            "replay",
            replay_store(d / "demos.zarr"),
            "--workers",
            "2",
            "--quiet",
            "--out",
            "out",
        ],
        2,
        check_results_marked_interrupted,
    ),
    "train": (
        lambda d: [
            "advdex-train",
            make_store(d / "gripper.zarr", "gripper"),
            "--steps",
            "100000",
            "--batch",
            "8",
            "--out",
            "out",
            *TINY_SETS,
            *FAST,
            "--workers",
            "1",
        ],
        1,
        check_checkpoint_complete,
    ),
}
# make test: every command once, each signal twice (trials and replay share the runner; demos and train have
# their own loops); `make long` (-m long): every command with both signals. Each case costs a tool's start.
QUICK = {("trials", "INT"), ("replay", "TERM"), ("demos", "TERM"), ("train", "INT")}
CASES = [
    pytest.param(name, signal_name, marks=() if (name, signal_name) in QUICK else pytest.mark.long)
    for name in COMMANDS
    for signal_name in ("INT", "TERM")
]


@needs_exe
@pytest.mark.parametrize("name, signal_name", CASES)
def test_a_background_command_interrupted_exits_130_and_leaves_no_worker_nor_half_file(tmp_path, name, signal_name):
    command, n_workers, check_output = COMMANDS[name]
    result = interrupt(command(tmp_path), tmp_path, signal_name, n_workers)
    assert result.code == 130 and "Traceback" not in result.stderr, (result.code, result.stderr)
    assert "interrupted" in result.stderr.splitlines()[-1], result.stderr
    assert len(result.workers) >= n_workers and not result.left, f"workers still alive: {result.left}"
    check_output(tmp_path / "out")
    left = [p for p in hidden_files(tmp_path, tmp_path / "out") if p.name != ".demos.partial"]  # kept for --resume
    assert not left, left
