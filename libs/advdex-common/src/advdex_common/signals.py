"""Signal handling every tool shares (docs/conventions.md, "Exit codes"): SIGINT and SIGTERM interrupt (exit
130), even when the tool was started with SIGINT ignored, and worker processes die with their parent."""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _interrupt(signum, frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def interrupt_on_signals():
    """SIGINT and SIGTERM raise KeyboardInterrupt in the main thread, which ``run_cli`` turns into exit 130.

    A shell starts a background job (``cmd &`` in a script) with SIGINT ignored, and Python keeps an ignored
    SIGINT ignored, so without this such a run could not be interrupted; SIGTERM's default would kill the process
    without cleaning up (exit 143). Commands that handle them themselves (advdex-train saves a checkpoint first)
    install their own handlers over these. The previous handlers come back on exit (a tool run in process)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {
        signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler),
        signal.SIGTERM: signal.signal(signal.SIGTERM, _interrupt),
    }
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def die_with_parent() -> None:
    """In a worker process: be killed (SIGKILL) when the parent dies, however it dies, instead of running on
    as an orphan (Linux: prctl PR_SET_PDEATHSIG; elsewhere the parent's own cleanup stops its workers)."""
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        return  # not permitted here (some sandboxes): the parent's cleanup still stops the worker
    parent = multiprocessing.parent_process()
    if parent is not None and os.getppid() != parent.pid:  # the parent died before prctl took effect
        os._exit(1)
