"""Trial records and summaries: the Wilson interval, the summary JSON, its rich and Markdown tables, the results
directory (written atomically) and the merge of shards."""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

from rich.table import Table

from advdex_common.errors import InputError
from advdex_common.files import check_new, temporary_name, write_text

FORMAT, VERSION = "advdex-eval-trials", 1
Z95 = 1.959964
TRIALS, SUMMARY, VIDEOS = "trials.jsonl", "summary.json", "videos"
RUN_KEYS = ("policy", "seed", "embodiment", "variant", "trials_per_task", "settings")  # what shards must share


def wilson(successes: int, n: int, z: float = Z95) -> list[float] | None:
    """The Wilson score interval [lo, hi] of a binomial proportion; None for n = 0."""
    if n == 0:
        return None
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [0.0 if successes == 0 else centre - half, 1.0 if successes == n else centre + half]


def rate(records: list[dict]) -> dict:
    """Success rate, counts and Wilson 95% interval of some trials; errors count as failures."""
    n, k = len(records), sum(bool(r["success"]) for r in records)
    return {
        "success_rate": k / n if n else None,
        "n_trials": n,
        "n_success": k,
        "n_error": sum(r["status"] == "error" for r in records),
        "ci95": wilson(k, n),
    }


def clip_counts(records: list[dict]) -> dict:
    """How often the arm's and fingers' limits clipped the commands of some trials: the clipped control steps
    of the steps run, and the trials with any. Only records that counted them take part (not errors, nor the
    records of a version before the limits)."""
    counted = [r for r in records if r.get("clipped_steps") is not None]
    return {
        "clipped_steps": sum(r["clipped_steps"] for r in counted),
        "n_steps": sum(r["steps"] for r in counted),
        "n_clipped_trials": sum(r["clipped_steps"] > 0 for r in counted),
        # frames of the executed chunks the hand could not reach (the fingertip mapping: its nearest pose ran)
        "unreachable_frames": sum(r.get("unreachable_frames") or 0 for r in counted),
    }


def speed_counts(records: list[dict]) -> dict:
    """The trials in which an object moved faster than falling and the arm explain (``object_speed``): a
    simulation artefact to look at, not a policy's doing."""
    return {"n_implausible_speed": sum(bool(r.get("implausible_speed")) for r in records)}


def summarize(
    records: list[dict],
    run: dict,
    tasks: list[str],
    *,
    n_planned: int,
    plan_size: int,
    shard: str | None,
    interrupted: bool,
    wall_s: float | None = None,
) -> dict:
    """The summary JSON of the records of one run (or of merged shards)."""
    by_task = {t: [r for r in records if r["task"] == t] for t in tasks}
    return {
        "format": FORMAT,
        "version": VERSION,
        **{k: run[k] for k in RUN_KEYS},
        "shard": shard,
        "plan_size": plan_size,
        "n_planned": n_planned,
        "n_done": len(records),
        "complete": len(records) == n_planned,
        "interrupted": interrupted,
        "tasks": {t: {**rate(rs), **clip_counts(rs), **speed_counts(rs)} for t, rs in by_task.items()},
        "overall": {**rate(records), **clip_counts(records), **speed_counts(records), "n_tasks": len(tasks)},
        "trials_file": TRIALS,
        "wall_s": wall_s,
    }


def _percent(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"


def _rows(summary: dict) -> list[tuple[str, ...]]:
    items = [*summary["tasks"].items(), ("overall", summary["overall"])]
    return [
        (
            name,
            f"{s['n_success']}/{s['n_trials']}",
            _percent(s["success_rate"]),
            "n/a" if s["ci95"] is None else f"[{_percent(s['ci95'][0])}, {_percent(s['ci95'][1])}]",
            str(s["n_error"]),
            f"{s['clipped_steps']}/{s['n_steps']}",
        )
        for name, s in items
    ]


def _title(summary: dict) -> str:
    done = "" if summary["complete"] else f", {summary['n_done']} of {summary['n_planned']} trials"
    shard = f", shard {summary['shard']}" if summary["shard"] else ""
    return (
        f"advdex-eval trials: {summary['policy']} on {summary['embodiment']} "
        f"(seed {summary['seed']}, variant {summary['variant']}{shard}{done})"
    )


COLUMNS = ("task", "success", "rate", "95% CI (Wilson)", "errors", "clipped steps")


def rich_table(summary: dict) -> Table:
    table = Table(title=_title(summary))
    for title in COLUMNS:
        table.add_column(title, justify="left" if title == "task" else "right", no_wrap=True)
    rows = _rows(summary)
    for row in rows[:-1]:
        table.add_row(*row)
    table.add_section()
    table.add_row(*rows[-1], style="bold")
    return table


def markdown_table(summary: dict) -> str:
    lines = [f"**{_title(summary)}**", "", "| " + " | ".join(COLUMNS) + " |", "|---|--:|--:|--:|--:|--:|"]
    rows = _rows(summary)
    lines += ["| " + " | ".join(row) + " |" for row in rows[:-1]]
    lines.append("| " + " | ".join(f"**{cell}**" for cell in rows[-1]) + " |")
    return "\n".join(lines) + "\n"


def jsonl(records: list[dict]) -> str:
    return "".join(json.dumps(r) + "\n" for r in sorted(records, key=lambda r: r["index"]))


class ResultsDir:
    """A results directory being written. Records go to a temporary ``.trials.jsonl.tmp-*`` as trials finish
    (flushed, so a watcher can follow them); ``finish`` writes ``trials.jsonl`` (sorted by plan index) and
    ``summary.json`` by renames, and moves the videos, written under a temporary sibling, to ``videos/``."""

    def __init__(self, path: Path, overwrite: bool, videos: bool = False):
        self.path = Path(path)
        for name in (TRIALS, SUMMARY, *((VIDEOS,) if videos else ())):
            check_new(self.path / name, overwrite)
        self.created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        self.partial = self.path / temporary_name(TRIALS)
        self.video_dir = self.path / temporary_name(VIDEOS) if videos else None
        if self.video_dir is not None:
            self.video_dir.mkdir()
        self.file = open(self.partial, "w")  # noqa: SIM115 (closed by finish / discard)
        self.records: list[dict] = []

    def add(self, record: dict) -> None:
        self.records.append(record)
        self.file.write(json.dumps(record) + "\n")
        self.file.flush()

    def finish(self, summary: dict) -> Path:
        """Publish trials.jsonl, the videos and summary.json (last); returns the summary's path."""
        self.file.close()
        write_text(self.path / TRIALS, jsonl(self.records))
        if self.video_dir is not None:
            final = self.path / VIDEOS
            if final.exists():
                shutil.rmtree(final)
            self.video_dir.rename(final)
        self.partial.unlink(missing_ok=True)
        return write_text(self.path / SUMMARY, json.dumps(summary, indent=2) + "\n")

    def discard(self) -> None:
        """Remove the temporary files, and the directory if this run made it (after an error)."""
        self.file.close()
        self.partial.unlink(missing_ok=True)
        if self.video_dir is not None:
            shutil.rmtree(self.video_dir, ignore_errors=True)
        if self.created and not any(self.path.iterdir()):
            self.path.rmdir()


def read_results(source: str) -> tuple[Path, dict, list[dict]]:
    """A results directory (or its summary.json) -> (directory, summary, trial records)."""
    path = Path(source)
    root = path.parent if path.name == SUMMARY else path
    try:
        summary = json.loads((root / SUMMARY).read_text())
        lines = (root / summary.get("trials_file", TRIALS)).read_text().splitlines()
    except FileNotFoundError as err:
        raise InputError(f"{source}: not a results directory of advdex-eval trials ({err.filename} missing)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{root / SUMMARY}: not valid JSON ({err})") from None
    if summary.get("format") != FORMAT or summary.get("version") != VERSION:
        got = (summary.get("format"), summary.get("version"))
        raise InputError(f"{root / SUMMARY}: is {got}, expected format {FORMAT!r} version {VERSION}")
    records = []
    for k, line in enumerate(lines, 1):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as err:
            raise InputError(f"{root / TRIALS}:{k}: not a JSON line ({err})") from None
    return root, summary, records


def merge(sources: list[str], out: Path) -> tuple[dict, list[dict], list[str]]:
    """Combine shards' results: (summary, records with video paths relative to ``out``, warnings). The shards
    must come from the same run (policy, seed, embodiment, variant, settings, tasks); a trial in two of them
    is an error, missing trials make the summary incomplete."""
    loaded = [read_results(s) for s in sources]
    first_root, first, _ = loaded[0]
    records: dict[int, dict] = {}
    owner: dict[int, Path] = {}
    for root, summary, rows in loaded:
        for key in (*RUN_KEYS, "plan_size"):
            if summary.get(key) != first.get(key):
                raise InputError(
                    f"{root} and {first_root} are not shards of one run: {key} is "
                    f"{summary.get(key)!r} vs {first.get(key)!r}"
                )
        if list(summary["tasks"]) != list(first["tasks"]):
            raise InputError(f"{root} and {first_root} are not shards of one run: tasks differ")
        for r in rows:
            if r["index"] in records:
                raise InputError(
                    f"trial {r['index']} ({r['task']} #{r['trial']}) is in both {owner[r['index']]} and "
                    f"{root}; merge each shard once"
                )
            if r.get("video"):
                r = {**r, "video": os.path.relpath(root / r["video"], out)}
            records[r["index"]], owner[r["index"]] = r, root
    rows = [records[i] for i in sorted(records)]
    summary = summarize(
        rows,
        first,
        list(first["tasks"]),
        n_planned=first["plan_size"],
        plan_size=first["plan_size"],
        shard=None,
        interrupted=any(s["interrupted"] for _, s, _ in loaded),
    )
    summary["merged_from"] = [str(root) for root, _, _ in loaded]
    warnings = []
    if not summary["complete"]:
        warnings.append(
            f"warning: {summary['plan_size'] - len(rows)} of {summary['plan_size']} trials are missing "
            "from the shards given; the summary is incomplete"
        )
    return summary, rows, warnings
