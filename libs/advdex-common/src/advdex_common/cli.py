"""Conventions shared by the four command-line tools (docs/conventions.md)."""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Iterable

import typer
from rich.console import Console

from advdex_common.errors import InputError
from advdex_common.signals import interrupt_on_signals

# docs/conventions.md, "Exit codes"
EXIT_OK = 0
EXIT_FAILED = 1  # the job ran and its outcome is a failure the command reports (too few demos, NaN predictions)
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 70  # a bug: the traceback on stderr (sysexits' EX_SOFTWARE), never mistaken for an outcome
EXIT_INTERRUPTED = 130

stderr = Console(stderr=True, highlight=False)


def fail(message: str) -> None:
    """Print the one-line ``error: ...`` to stderr."""
    print(f"error: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def run_cli(app: typer.Typer) -> None:
    """Run a typer app and map exceptions to the contract's exit codes, with no traceback for bad input."""
    try:
        with interrupt_on_signals():
            code = typer.main.get_command(app).main(standalone_mode=False)
        sys.exit(code if isinstance(code, int) else EXIT_OK)
    except typer.Exit as err:
        sys.exit(getattr(err, "exit_code", EXIT_OK))
    except (typer.Abort, KeyboardInterrupt):
        fail("interrupted")
        sys.exit(EXIT_INTERRUPTED)
    except typer.exceptions.TyperException as err:  # usage errors of the command line
        message = err.format_message() if hasattr(err, "format_message") else str(err)
        if type(err).__name__ == "NoArgsIsHelpError":
            print(message, file=sys.stderr)
        else:
            fail(message)
        sys.exit(EXIT_BAD_INPUT)
    except InputError as err:
        fail(str(err))
        sys.exit(EXIT_BAD_INPUT)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        sys.exit(EXIT_OK)
    except Exception:
        traceback.print_exc()
        sys.exit(EXIT_INTERNAL)


def paths_from_args_or_stdin(args: Iterable[str] | None) -> list[str]:
    """Input paths from the arguments; when none are given (or ``-``), one per line from stdin."""
    args = [a for a in (args or [])]
    if args and args != ["-"]:
        return args
    if sys.stdin is None or sys.stdin.isatty():
        raise InputError("no input given: pass paths as arguments or pipe them on stdin, one per line")
    paths = [line.strip() for line in sys.stdin if line.strip()]
    if not paths:
        raise InputError("no input given: stdin was empty (expected paths, one per line)")
    return paths


def emit(path_or_uri: str) -> None:
    """Write one result path or URI to stdout, the only thing stdout carries."""
    print(path_or_uri, flush=True)


def progress(items: list, description: str, *, quiet: bool = False):
    """Iterate ``items`` with a rich progress bar on stderr, or plain lines when stderr is not a terminal."""
    total = len(items)
    if quiet or total == 0:
        yield from items
        return
    if stderr.is_terminal:
        from rich.progress import Progress

        with Progress(console=stderr, transient=True) as bar:
            task = bar.add_task(description, total=total)
            for item in items:
                yield item
                bar.advance(task)
        return
    step = max(1, total // 10)
    for k, item in enumerate(items, 1):
        yield item
        if k % step == 0 or k == total:
            print(f"{description}: {k}/{total}", file=sys.stderr, flush=True)


def note(message: str, *, quiet: bool = False) -> None:
    """A log line on stderr."""
    if not quiet:
        print(message, file=sys.stderr, flush=True)
