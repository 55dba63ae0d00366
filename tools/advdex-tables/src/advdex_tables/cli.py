"""The ``advdex-tables`` command: one subcommand per target of the paper (docs/tables.md), each a chain of
stages under ``--work`` (skipped when their file exists) and its result files under ``--results``."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from advdex_common.cli import EXIT_FAILED, emit, fail, note, run_cli
from advdex_common.files import write_json, write_text
from advdex_tables.commands import CommandFailed, Log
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
    build: Callable[[Log, Path, Profile, Path], dict],
    render: Callable[[dict, Profile], str],
) -> None:
    """Run ``build`` (the stages and the scoring), then write ``<target>.json`` and ``<target>.md`` with the
    provenance; stdout gets their paths, and the figures'."""
    from advdex_tables import provenance

    profile = get_profile(profile_name)
    work = work or Path("out/tables") / profile.name
    results = results or Path("results") / profile.name
    results.mkdir(parents=True, exist_ok=True)
    started, log = time.time(), Log()
    try:
        result = build(log, work, profile, results)
    except CommandFailed as err:  # its own error line is above; the stages it finished stay for the next run
        fail(f"{target}: {err}; the finished stages are in {work}, and the next run starts after them")
        raise typer.Exit(EXIT_FAILED) from None
    record = provenance.record(target, profile.name, [*profile.seeds], log.commands, started)
    text = render(result, profile)
    if profile.name == "smoke":
        text = SMOKE_NOTE + "\n\n" + text
    paths = [write_json(results / f"{target}.json", {**result, "provenance": record})]
    paths.append(write_text(results / f"{target}.md", f"# {TITLES[target]}\n\n{text}{_provenance_markdown(record)}"))
    note(text, quiet=quiet)
    for path in paths + [Path(p) for p in result.get("figures", [])]:
        emit(str(path))


TITLES = {
    "table1": "Table 1: hand-action prediction on unseen data (mm)",
    "tsne": "Figure 4: t-SNE of z_t, without and with the GRL",
    "table2": "Table 2: success rates on the seen tasks, unseen objects and environment (%)",
    "table3": "Table 3: success rates on the human-only tasks via co-training (%)",
    "fewshot": "Few-shot fine-tuning: grasp_single success at 0, 5 and 20 demonstrations (%)",
}


def _without_results(build):
    return lambda log, work, profile, results: build(log, work, profile)


@app.command()
def table1(
    profile: ProfileOption = "small", work: WorkOption = None, results: ResultsOption = None, quiet: QuietOption = False
) -> None:
    """Table 1: hand-action prediction (d_h-o, MPJPE, MWTE in mm) on OmniShare-Unseen and HOI4D, open loop."""
    from advdex_tables.table1 import markdown, table1

    run_target("table1", profile, work, results, quiet, _without_results(table1), markdown)


@app.command()
def tsne(
    profile: ProfileOption = "small", work: WorkOption = None, results: ResultsOption = None, quiet: QuietOption = False
) -> None:
    """Figure 4: t-SNE panels of z_t in pretraining and post-training, without and with the GRL."""
    from advdex_tables.figure4 import figure4, markdown

    run_target("tsne", profile, work, results, quiet, figure4, markdown)


@app.command()
def table2(
    profile: ProfileOption = "small", work: WorkOption = None, results: ResultsOption = None, quiet: QuietOption = False
) -> None:
    """Table 2: closed-loop success on the five seen tasks, unseen objects and the unseen environment."""
    from advdex_tables.closed_loop import table2, table2_markdown

    run_target("table2", profile, work, results, quiet, _without_results(table2), table2_markdown)


@app.command()
def table3(
    profile: ProfileOption = "small", work: WorkOption = None, results: ResultsOption = None, quiet: QuietOption = False
) -> None:
    """Table 3: closed-loop success on the four human-only tasks after co-training."""
    from advdex_tables.closed_loop import table3, table3_markdown

    run_target("table3", profile, work, results, quiet, _without_results(table3), table3_markdown)


@app.command()
def fewshot(
    profile: ProfileOption = "small", work: WorkOption = None, results: ResultsOption = None, quiet: QuietOption = False
) -> None:
    """The few-shot figure: grasp_single success at 0, 5 and 20 DexH13 demonstrations."""
    from advdex_tables.closed_loop import fewshot, fewshot_markdown

    run_target("fewshot", profile, work, results, quiet, fewshot, fewshot_markdown)


def main() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco: it picks its GL backend then
    run_cli(app)
