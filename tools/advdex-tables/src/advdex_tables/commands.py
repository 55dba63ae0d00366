"""The toolkit's commands, run in this process exactly as their command lines say, and stages that are skipped
when their output exists.

A target runs a few dozen commands; as separate processes each would pay the start of torch and MuJoCo (4-10 s
on this 2-core CPU), more than the smoke profile's whole budget. So a command line (``["advdex-train", "train",
...]``) runs through its tool's typer app in this process, its stdout captured, and the same line goes into the
result files: a user can run it as it is."""

from __future__ import annotations

import importlib
import io
import shlex
import time
from collections.abc import Callable
from contextlib import redirect_stdout
from dataclasses import dataclass, field
from pathlib import Path

import typer

from advdex_common.cli import EXIT_INTERRUPTED
from advdex_common.files import write_text

APPS = {  # console script -> its typer app (the tools' pyproject.toml [project.scripts])
    "advdex-eval": "advdex_eval.cli",
    "advdex-train": "advdex_train.cli",
    "jaas-map": "jaas_map.cli",
    "hand-metrics": "hand_metrics.cli",
}


def options(**values) -> list[str]:
    """``--name value`` pairs of a command line in order (``image_size`` -> ``--image-size``; None leaves one
    out)."""
    pairs = [(f"--{name.replace('_', '-')}", str(value)) for name, value in values.items() if value is not None]
    return [arg for pair in pairs for arg in pair]


class CommandFailed(RuntimeError):
    """A command ended with a non-zero exit code (its own error line is already on stderr)."""


def run_command(command: list[str]) -> list[str]:
    """Run one command line of the toolkit in this process; the lines it printed on stdout (its outputs' paths).
    Bad input raises the tool's InputError, which the caller's CLI reports as exit 2."""
    tool, *args = command
    app = importlib.import_module(APPS[tool]).app
    out = io.StringIO()
    with redirect_stdout(out):
        try:
            code = typer.main.get_command(app).main(args=args, prog_name=tool, standalone_mode=False)
        except typer.Exit as exit_:
            code = exit_.exit_code
    if code == EXIT_INTERRUPTED:  # the command saved what it finished; so does this target: exit 130 too
        raise KeyboardInterrupt
    if code not in (0, None):
        raise CommandFailed(f"{shlex.join(command)} exited {code}")
    return [line for line in out.getvalue().splitlines() if line.strip()]


@dataclass
class Log:
    """The command lines a target ran or found done, in order, for its result files."""

    commands: list[dict] = field(default_factory=list)

    def stage(self, target: Path, *commands: list[str], done: Callable[[Path], bool] = Path.exists) -> Path:
        """Run ``commands`` unless ``done(target)`` (by default: it exists; every tool writes its output
        atomically, so an existing target is a finished stage); record them either way."""
        done = done(Path(target))
        for command in commands:
            self.run(command, skip=done)
        return Path(target)

    def run(self, command: list[str], skip: bool = False) -> list[str]:
        """Run (unless ``skip``) and record one command line with its wall time; its stdout lines."""
        start = time.perf_counter()
        lines = [] if skip else run_command(command)
        wall = None if skip else round(time.perf_counter() - start, 2)
        self.commands.append({"command": shlex.join(command), "skipped": skip, "wall_s": wall})
        return lines

    def output(self, target: Path, command: list[str], done: Callable[[Path], bool] = Path.exists) -> Path:
        """A stage whose result is the command's stdout (a ``--json`` summary), written to ``target``."""
        done = done(Path(target))
        lines = self.run(command, skip=done)
        if not done:
            write_text(Path(target), "\n".join(lines) + "\n")
        return Path(target)
