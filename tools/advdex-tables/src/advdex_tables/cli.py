"""The ``advdex-tables`` command: one subcommand per target of the paper (docs/tables.md), each a chain of
stages under ``--work`` (skipped when their file exists) and its result files under ``--results``."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from advdex_common.cli import emit, note, run_cli
from advdex_common.files import write_json, write_text
from advdex_tables.commands import Log
from advdex_tables.profiles import Profile, get_profile

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="The paper's tables and figures from simulated data, stage by stage; see docs/tables.md.",
)


@app.callback()
def targets() -> None:
    """One subcommand per target: table1, tsne, table2, table3, fewshot."""


ProfileOption = Annotated[str, typer.Option(help="smoke (any numbers, minutes), small (this CPU), paper (a GPU)")]
WorkOption = Annotated[Path | None, typer.Option(help="stages' files: stores, checkpoints [out/tables/PROFILE]")]
ResultsOption = Annotated[Path | None, typer.Option(help="result files [results/PROFILE]")]
QuietOption = Annotated[bool, typer.Option(help="no table on stderr")]
SMOKE_NOTE = (
    "**Smoke profile**: a few demonstrations and a few training steps of a tiny policy. These numbers test the "
    "pipeline; they mean nothing about the method."
)


def _provenance_markdown(provenance: dict) -> str:
    m = provenance["machine"]
    return (
        f"\nProfile `{provenance['profile']}`, commit `{provenance['commit']}`, seeds {provenance['seeds']}, "
        f"{m['host']} ({m['processor']}, {m['usable_cpus']} of {m['cpus']} CPUs, load {m['load_average']}, "
        f"CUDA {m['cuda'] or 'none'}), started {provenance['started']}, {provenance['wall_s']} s; "
        f"its {len(provenance['commands'])} commands are in the JSON file beside this one.\n"
    )


def run_target(
    target: str,
    profile_name: str,
    work: Path | None,
    results: Path | None,
    quiet: bool,
    build: Callable[[Log, Path, Profile], dict],
    render: Callable[[dict, Profile], str],
    seeds: Callable[[Profile], list[int]] = lambda p: list(p.seeds),
) -> None:
    """Run ``build`` (the stages and the scoring), then write ``<target>.json`` and ``<target>.md`` with the
    provenance; stdout gets their paths."""
    from advdex_tables import provenance

    profile = get_profile(profile_name)
    work = work or Path("out/tables") / profile.name
    results = results or Path("results") / profile.name
    started, log = time.time(), Log()
    result = build(log, work, profile)
    record = provenance.record(target, profile.name, seeds(profile), log.commands, started)
    text = render(result, profile)
    if profile.name == "smoke":
        text = SMOKE_NOTE + "\n\n" + text
    results.mkdir(parents=True, exist_ok=True)
    paths = [write_json(results / f"{target}.json", {**result, "provenance": record})]
    paths.append(write_text(results / f"{target}.md", text + _provenance_markdown(record)))
    note(text, quiet=quiet)
    for path in paths + [Path(p) for p in result.get("figures", [])]:
        emit(str(path))


@app.command()
def table1(
    profile: ProfileOption = "small", work: WorkOption = None, results: ResultsOption = None, quiet: QuietOption = False
) -> None:
    """Table 1: hand-action prediction (d_h-o, MPJPE, MWTE in mm) on OmniShare-Unseen and HOI4D, open loop."""
    from advdex_tables.table1 import markdown
    from advdex_tables.table1 import table1 as build

    run_target("table1", profile, work, results, quiet, build, markdown)


def main() -> None:
    run_cli(app)
