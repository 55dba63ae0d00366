"""What every result file records: the commit, the commands, the seeds and the machine."""

from __future__ import annotations

import os
import platform
import subprocess
import time
from pathlib import Path


def _git(*args: str) -> str:
    here = Path(__file__).parent
    return subprocess.run(["git", *args], cwd=here, capture_output=True, text=True, check=True).stdout.strip()


def commit() -> str:
    """The working tree's commit, with ``-dirty`` when tracked files other than committed results (``results/``,
    which the targets rewrite) have uncommitted changes; ``unknown`` outside git."""
    try:
        changed = _git("status", "--porcelain", "--untracked-files=no", "--", ":/", ":(exclude,top)results")
        head, dirty = _git("rev-parse", "HEAD"), bool(changed)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("-dirty" if dirty else "")


def machine() -> dict:
    import torch

    return {
        "host": platform.node(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0)),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
        "python": platform.python_version(),
        "torch": torch.__version__,
    }


def record(target: str, profile: str, seeds: list[int], commands: list[dict], started: float) -> dict:
    """The provenance block of a result file."""
    return {
        "target": target,
        "profile": profile,
        "commit": commit(),
        "seeds": seeds,
        "commands": commands,
        "machine": machine(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "wall_s": round(time.time() - started, 1),
    }
