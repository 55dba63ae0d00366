"""The two ways the tests run a tool: ``invoke`` runs its ``main()`` in this process (argv, stdin, exit code, as
its console script would, without an interpreter start and torch import per call), ``shell`` runs a command line
in bash as a user types it (the installed console scripts, pipes). Error cases and most runs use ``invoke``; a
few end-to-end tests per tool use ``shell``."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from unittest import mock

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
