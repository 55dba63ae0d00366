"""Every tool can be interrupted, even started with SIGINT ignored (``cmd &`` in a script), and exits 130 on
SIGINT or SIGTERM; a worker that called die_with_parent dies with its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

SLEEPER = """
import sys, time, typer
from advdex_common.cli import run_cli
app = typer.Typer()
@app.command()
def main():
    print("ready", flush=True)
    time.sleep(30)
run_cli(app)
"""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_background_run_is_interrupted_with_exit_130(signum):
    ignore_sigint = lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)  # noqa: E731 what `cmd &` does
    proc = subprocess.Popen(
        [sys.executable, "-c", SLEEPER],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=ignore_sigint,
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        proc.send_signal(signum)
        assert proc.wait(timeout=10) == 130
        assert "Traceback" not in proc.stderr.read()
    finally:
        proc.kill()
        proc.wait()


ORPHAN = """
import multiprocessing, os, sys, time
from advdex_common.signals import die_with_parent
def worker():
    die_with_parent()
    time.sleep(60)
if __name__ == "__main__":
    p = multiprocessing.get_context("spawn").Process(target=worker)
    p.start()
    print(p.pid, flush=True)
    time.sleep(60)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_worker_dies_with_its_parent(tmp_path):
    script = tmp_path / "orphan.py"
    script.write_text(ORPHAN)
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = int(parent.stdout.readline())
    time.sleep(1.0)  # the worker has imported and called die_with_parent
    parent.kill()
    parent.wait()
    for _ in range(50):
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(worker, signal.SIGKILL)
    pytest.fail("the worker outlived its parent")
