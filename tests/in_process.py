"""Run a tool's ``main()`` in this process, as its console script would (argv, stdin, exit code), in a fraction of
the time a subprocess takes: what the reliability and fuzz tests use to check the exit-code contract."""

from __future__ import annotations

import io
import sys
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from unittest import mock


@dataclass
class Result:
    code: int
    stdout: str
    stderr: str

    @property
    def one_line_error(self) -> bool:
        """Exit 2 with exactly one ``error: ...`` line on stderr (docs/conventions.md)."""
        lines = self.stderr.splitlines()
        return self.code == 2 and len(lines) == 1 and lines[0].startswith("error: ")


def invoke(main, *args: str, stdin: str = "") -> Result:
    """``main()`` with ``sys.argv = [tool, *args]``; an exception other than SystemExit propagates (a traceback
    the user would see), so a test that expects an exit code fails on it."""
    out, err = io.StringIO(), io.StringIO()
    with mock.patch.object(sys, "argv", ["tool", *map(str, args)]), mock.patch.object(sys, "stdin", io.StringIO(stdin)):
        with redirect_stdout(out), redirect_stderr(err):
            try:
                main()
                code = 0
            except SystemExit as exit_:
                code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    return Result(code, out.getvalue(), err.getvalue())
