"""advdex-eval demos, killed and resumed (docs/advdex-eval.md, "Killed runs and --resume"): a run killed after
some episodes leaves nothing in --out but its partial run; a new run there must say --resume or --overwrite;
--resume runs only the episodes the journal lacks and writes the same files as a run never killed; a journal
line cut short is run again; a resume with other options is refused, naming the option.

The episodes come from the press_button test policy on the gripper at 32 px, in this process (--workers 0)."""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json
from pathlib import Path

import numpy as np
import pytest
from tests.advdex_eval.press_policy import TARGET

from advdex_common.errors import InputError
from advdex_eval import demo_run
from advdex_eval.demo_journal import EPISODES, PARTIAL
from advdex_eval.demo_run import record_demos
from advdex_eval.runner.registry import POLICIES, PolicyEntry
from advdex_eval.sim.render import rendering_error

ROOT = Path(__file__).resolve().parents[2]
ARGS = dict(embodiment="gripper", task="press_button", n=3, policy="press", image_size=32, workers=0, quiet=True)


@pytest.fixture(autouse=True)
def press_registered(monkeypatch):
    if rendering_error():
        pytest.skip(rendering_error())
    monkeypatch.syspath_prepend(str(ROOT))
    monkeypatch.setitem(POLICIES, "press", PolicyEntry(TARGET, None, "presses the button (tests)"))


class Killed(BaseException):
    """What a kill does to the parent: it stops between two episodes, nothing after runs."""


def killed_after(monkeypatch, episodes: int) -> None:
    """The next record_demos stops dead once ``episodes`` episodes are journaled."""
    progress = demo_run._progress

    def stop(record, records, n, quiet):
        progress(record, records, n, quiet)
        if len(records) >= episodes:
            raise Killed

    monkeypatch.setattr(demo_run, "_progress", stop)


def arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def test_a_killed_run_resumes_where_it_stopped_and_writes_what_an_unkilled_run_writes(tmp_path, monkeypatch):
    clean = record_demos(out=tmp_path / "clean", **ARGS)
    out = tmp_path / "killed"
    killed_after(monkeypatch, 2)
    with pytest.raises(Killed):
        record_demos(out=out, **ARGS)
    assert sorted(p.name for p in out.iterdir()) == [PARTIAL]  # nothing half-written in --out itself
    assert len((out / PARTIAL / EPISODES).read_text().splitlines()) == 2
    monkeypatch.undo()
    monkeypatch.syspath_prepend(str(ROOT))
    monkeypatch.setitem(POLICIES, "press", PolicyEntry(TARGET, None, "presses the button (tests)"))
    with pytest.raises(InputError, match="holds a killed run's 2 finished episodes; pass --resume"):
        record_demos(out=out, **ARGS)
    resumed = record_demos(out=out, resume=True, **ARGS)
    assert resumed.complete and resumed.summary["resumed_episodes"] == 2
    assert resumed.summary["n_episodes"] == clean.summary["n_episodes"] == 3
    assert [p.name for p in resumed.files] == [p.name for p in clean.files]
    for a, b in zip(resumed.files, clean.files, strict=True):
        x, y = arrays(a), arrays(b)
        assert x.keys() == y.keys()
        for key in x:
            np.testing.assert_array_equal(x[key], y[key], err_msg=key)
    assert not (out / PARTIAL).exists()  # a finished run removes its partial run


def test_a_cut_journal_line_runs_again_and_other_options_are_refused(tmp_path, monkeypatch):
    out = tmp_path / "d"
    killed_after(monkeypatch, 2)
    with pytest.raises(Killed):
        record_demos(out=out, **ARGS)
    journal = out / PARTIAL / EPISODES
    lines = journal.read_text().splitlines()
    journal.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # killed while writing the second line
    monkeypatch.undo()
    monkeypatch.syspath_prepend(str(ROOT))
    monkeypatch.setitem(POLICIES, "press", PolicyEntry(TARGET, None, "presses the button (tests)"))
    with pytest.raises(InputError, match="has seed 0, this one 1"):
        record_demos(out=out, resume=True, **{**ARGS, "seed": 1})
    resumed = record_demos(out=out, resume=True, **ARGS)
    assert resumed.complete and resumed.summary["resumed_episodes"] == 1
    assert json.loads((out / "demos.json").read_text())["n_success"] == 3
