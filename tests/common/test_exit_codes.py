"""The exit codes every tool's ``run_cli`` gives (docs/conventions.md, "Exit codes"): 0, 1 for a failed outcome
the command reports, 2 for bad input or usage (one line), 70 for a bug (with its traceback), 130 interrupted."""

from __future__ import annotations

import pytest
import typer
from tests.conftest import invoke

from advdex_common.cli import EXIT_FAILED, fail, run_cli
from advdex_common.errors import InputError

app = typer.Typer()


@app.command()
def job(outcome: str) -> None:
    if outcome == "failed":
        fail("2 of 3 episodes failed")
        raise typer.Exit(EXIT_FAILED)
    if outcome == "bad":
        raise InputError("x.npz: 'transl' has 11 frames, expected 12")
    if outcome == "bug":
        raise ZeroDivisionError("division by zero")
    if outcome == "interrupted":
        raise KeyboardInterrupt
    print("done")


def main() -> None:
    run_cli(app)


@pytest.mark.parametrize(
    ("outcome", "code", "stderr"),
    [
        ("ok", 0, ""),
        ("failed", 1, "error: 2 of 3 episodes failed\n"),
        ("bad", 2, "error: x.npz: 'transl' has 11 frames, expected 12\n"),
        ("interrupted", 130, ""),  # a command says what it kept (how to resume) itself
    ],
)
def test_each_outcome_has_its_code(outcome, code, stderr):
    result = invoke(main, outcome)
    assert (result.code, result.stderr) == (code, stderr)


def test_usage_errors_are_bad_input():
    result = invoke(main, "ok", "--colour", "red")
    assert result.one_line_error and "No such option: --colour" in result.stderr


def test_a_bug_is_exit_70_with_its_traceback(monkeypatch, capsys):
    monkeypatch.setattr("sys.argv", ["tool", "bug"])
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 70
    err = capsys.readouterr().err
    assert err.startswith("Traceback") and err.endswith("ZeroDivisionError: division by zero\n")
    with pytest.raises(AssertionError, match="internal error"):  # the tests' runner fails on it, whatever expected
        invoke(main, "bug")
