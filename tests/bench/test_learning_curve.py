"""bench/bench_learning.py --demos: every stage of the learning curve runs end to end on 4 tiny demos (the product's
recipe and both reference learners, the hold-still and scripted rows), merges its runs into the curve file and
draws the plot. No figure is asserted: these are seconds of training."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
needs_exe = pytest.mark.skipif(shutil.which("advdex-train") is None, reason="console scripts not installed")


@needs_exe
@pytest.mark.slow
def test_the_curve_stages_run_on_four_tiny_demos(tmp_path):
    curve, plot = tmp_path / "curve.json", tmp_path / "curve.png"
    command = [
        sys.executable,
        str(ROOT / "bench" / "bench_learning.py"),
        "--demos", "4",
        "--learner", "default", "--learner", "regression", "--learner", "oracle-mlp",
        "--held-out", "2", "--trials", "1", "--epochs", "0.05", "--time-limit", "1",
        "--work", str(tmp_path / "work"), "--curve", str(curve), "--plot", "--plot-out", str(plot),
    ]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}
    result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert result.returncode == 0, result.stderr + (tmp_path / "work" / "curve" / "log.txt").read_text()
    runs = json.loads(curve.read_text())["runs"]
    assert sorted(r["learner"] for r in runs) == ["default", "hold", "oracle-mlp", "regression", "scripted"]
    fields = {"learner", "task", "demos", "demo_seed", "train_args", "replan", "steps", "batch", "wall_s"}
    fields |= {"open_loop", "successes", "trials", "commit"}
    for run in runs:
        assert fields <= run.keys() and run["trials"] == 1 and 0 <= run["successes"] <= 1
        if run["demos"] is not None:
            assert run["demos"] == 4 and set(run["open_loop"]["mwte_mm"]) == {"model", "hold_still"}
    assert plot.stat().st_size > 0
    again = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)  # every stage is done
    assert again.returncode == 0 and len(json.loads(curve.read_text())["runs"]) == 5
