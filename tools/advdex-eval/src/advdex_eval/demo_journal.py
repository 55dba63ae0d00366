"""The partial run of ``advdex-eval demos`` (docs/advdex-eval.md, "Demonstrations", "Killed runs and --resume"):
the hidden directory ``DIR/.demos.partial`` the workers write their files into, with ``run.json`` (what the run
is: its embodiment, task, seed, policy, settings) and ``episodes.jsonl`` (one line per finished episode, flushed
and synced as each finishes). A killed run leaves it behind, complete up to its last line, so ``--resume``
continues from there instead of running the finished episodes again; a finished run removes it."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from advdex_common.errors import InputError
from advdex_common.files import write_json

PARTIAL = ".demos.partial"
RUN, EPISODES = "run.json", "episodes.jsonl"


class Journal:
    """The partial run's directory: ``open`` it (new, or resumed), ``append`` each finished episode's record,
    ``remove`` it when the run is done."""

    def __init__(self, folder: Path, records: dict[int, dict]):
        self.folder, self.records = folder, records
        self._file = open(folder / EPISODES, "a", encoding="utf-8")

    @classmethod
    def open(cls, out: Path, run: dict, resume: bool, overwrite: bool) -> Journal:
        """The journal of ``run`` in ``out``: with ``resume``, the killed run's (its records, whose files are in
        the partial directory or, published by an interrupted run, in ``out``); else a new one. A partial run
        left in ``out`` is an error unless ``resume`` (continue it) or ``overwrite`` (start over)."""
        folder = Path(out) / PARTIAL
        if folder.exists() and not resume:
            if not overwrite:
                raise InputError(
                    f"{folder} holds a killed run's {len(_read_lines(folder / EPISODES))} finished episodes; pass "
                    "--resume to continue it, or --overwrite to start over"
                )
            shutil.rmtree(folder)
        if not folder.exists():
            folder.mkdir(parents=True)
            write_json(folder / RUN, run)
            return cls(folder, {})
        previous = _read_run(folder / RUN)
        differs = [key for key in sorted(set(run) | set(previous)) if run.get(key) != previous.get(key)]
        if differs:
            field = differs[0]
            raise InputError(
                f"--resume: the killed run in {folder} has {field} {previous.get(field)!r}, this one "
                f"{run.get(field)!r}; give the same options, or --overwrite to start over"
            )
        records = {}
        for record in _read_lines(folder / EPISODES):
            name = record.get("file")
            if name is None or (folder / name).is_file() or (Path(out) / name).is_file():
                records[int(record["index"])] = record
        return cls(folder, records)

    def append(self, record: dict) -> None:
        """Record one finished episode (its file is already complete in the partial directory)."""
        self.records[int(record["index"])] = record
        self._file.write(json.dumps(record) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def remove(self) -> None:
        self.close()
        shutil.rmtree(self.folder, ignore_errors=True)


def _read_run(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise InputError(f"--resume: {path} is unreadable ({err}); pass --overwrite to start over") from err


def _read_lines(path: Path) -> list[dict]:
    """The journal's records; a last line cut short by the kill is left out (its episode runs again)."""
    records = []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError:
        return records
    for line in lines:
        try:
            records.append(json.loads(line))
        except ValueError:
            break
    return records
