"""What every fuzz case checks (docs/conventions.md, "Exit codes"), and the hypothesis settings the fuzz tests
share: a few examples in ``make test``, FUZZ_EXAMPLES (default 300) under ``make fuzz`` (``-m fuzz``)."""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, Phase, given, settings

from advdex_common.cli import EXIT_FAILED

QUICK = 8
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", 300))
SETTINGS = dict(
    deadline=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
    database=None,
    phases=(Phase.explicit, Phase.generate),
)  # no shrinking: a case is a few tool runs


def check(result, intact_stdout: str, names: str | None = None) -> None:
    """Exit 0 with the intact result, or exit 2 with one ``error:`` line (naming ``names`` when given: the
    damaged file's path); a traceback, another exit code or a changed result fails."""
    assert "Traceback" not in result.stderr, result.stderr
    if result.code == EXIT_FAILED:  # hand-metrics: NaN predictions (a diverged model) are an outcome, one line
        assert result.stderr.splitlines()[-1].startswith("error: ") and "contain NaN" in result.stderr
    elif result.code == 0:
        assert result.stdout == intact_stdout, "exit 0 with a changed result"
    else:
        assert result.one_line_error, (result.code, result.stderr)
        assert names is None or names in result.stderr, f"the error does not name {names}: {result.stderr}"


def quick_and_long(body, **strategies):
    """The two tests of a fuzz case ``body``: QUICK examples (make test) and EXAMPLES marked fuzz (make fuzz)."""
    quick = settings(max_examples=QUICK, **SETTINGS)(given(**strategies)(body))
    long = pytest.mark.fuzz(settings(max_examples=EXAMPLES, **SETTINGS)(given(**strategies)(body)))
    return quick, long
