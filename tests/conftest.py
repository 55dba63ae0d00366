"""The two ways the tests run a tool: ``invoke`` runs its ``main()`` in this process (argv, stdin, exit code, as
its console script would, without an interpreter start and torch import per call), ``shell`` runs a command line
in bash as a user types it (the installed console scripts, pipes). Error cases and most runs use ``invoke``; a
few end-to-end tests per tool use ``shell``. Fixtures that build something several test directories read are
built here, once per session."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import pytest

from advdex_common.cli import EXIT_BAD_INPUT, EXIT_INTERNAL


@dataclass
class Result:
    code: int
    stdout: str
    stderr: str

    def __iter__(self):
        """``code, out, err = invoke(...)``."""
        return iter((self.code, self.stdout, self.stderr))

    @property
    def one_line_error(self) -> bool:
        """Exit 2 with exactly one ``error: ...`` line on stderr (docs/conventions.md)."""
        lines = self.stderr.splitlines()
        return self.code == EXIT_BAD_INPUT and len(lines) == 1 and lines[0].startswith("error: ")


def invoke(main, *args, stdin: str = "") -> Result:
    """``main()`` with ``sys.argv = [tool, *args]`` and ``stdin`` as its standard input. An internal error (exit
    70, a traceback) fails the test with that traceback, whatever exit code the test expects."""
    out, err = io.StringIO(), io.StringIO()
    with mock.patch.object(sys, "argv", ["tool", *map(str, args)]), mock.patch.object(sys, "stdin", io.StringIO(stdin)):
        with redirect_stdout(out), redirect_stderr(err):
            try:
                main()
                code = 0
            except SystemExit as exit_:
                code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    if code == EXIT_INTERNAL:
        raise AssertionError(f"internal error (exit {code}):\n{err.getvalue()}")
    return Result(code, out.getvalue(), err.getvalue())


def shell(
    command: str, cwd, *, check: bool = False, timeout: float | None = None, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run a shell command line exactly as a user would type it (bash, ``pipefail``), with ``env`` added to the
    environment; ``check``: fail the test with its stderr unless it exits 0. No time limit unless ``timeout``
    (seconds): on a busy 2-core machine a pipe of three tools can take minutes."""
    line = ["bash", "-o", "pipefail", "-c", command]
    environment = {**os.environ, **(env or {})}
    result = subprocess.run(line, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=environment)
    if check and result.returncode != 0:
        raise AssertionError(f"{command!r} failed ({result.returncode}):\n{result.stderr}")
    return result


@dataclass
class PipedRun:
    root: Path  # the working directory: ex/*.npz, x.zarr
    checkpoint: str  # the path advdex-train printed, relative to root (runs/ours-<time>)


ONE_THREAD = {"OMP_NUM_THREADS": "1"}  # tiny models: one torch thread each is faster on a busy 2-core machine


@pytest.fixture(scope="session")
def piped_run(tmp_path_factory) -> PipedRun:
    """The README's ``jaas-map --from mano ... | advdex-train`` (a tiny policy, 5 steps, the default recipe and
    output) in a shell, once per session: advdex-train's tests read its checkpoint, advdex-eval's predict and
    trials run on it."""
    from tests.advdex_train.conftest import FAST, TINY_SETS

    from jaas_map.examples import write_examples

    root = tmp_path_factory.mktemp("piped")
    write_examples("mano", root / "ex", n=2, frames=12)  # what `jaas-map example mano --out ex -n 2 --frames 12` writes
    tiny = " ".join(TINY_SETS + FAST)
    command = f"jaas-map --from mano ex/*.npz --out x.zarr --quiet | advdex-train --steps 5 --batch 8 {tiny} --quiet"
    (checkpoint,) = shell(command, root, check=True, env=ONE_THREAD).stdout.split()
    return PipedRun(root, checkpoint)
