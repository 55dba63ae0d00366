"""The ``advdex-tables`` command: one subcommand per target of the paper (docs/tables.md), each a chain of
stages under ``--work`` (skipped when their file exists) and its result files under ``--results``."""

from __future__ import annotations

import importlib
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from advdex_common.cli import EXIT_FAILED, emit, fail, note, run_cli
from advdex_common.files import write_json, write_text
from advdex_tables.commands import CommandFailed, Log
from advdex_tables.profiles import get_profile, with_seeds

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
SeedsOption = Annotated[
    str | None, typer.Option(help="training seeds of Table 1, comma-separated, instead of the profile's (e.g. 0)")
]
SMOKE_NOTE = (
    "**Smoke profile**: a few demonstrations and a few training steps of a tiny policy. These numbers test the "
    "pipeline; they mean nothing about the method."
)


def _provenance_markdown(provenance: dict) -> str:
    m, commands = provenance["machine"], provenance["commands"]
    ran = sum(not c["skipped"] for c in commands)
    return (
        f"\nProfile `{provenance['profile']}`, commit `{provenance['commit']}`, seeds {provenance['seeds']}, "
        f"{m['host']} ({m['processor']}, {m['usable_cpus']} of {m['cpus']} CPUs, load {m['load_average']}, "
        f"CUDA {m['cuda'] or 'none'}), started {provenance['started']}, {provenance['wall_s']} s; "
        f"its {len(commands)} commands ({ran} run now, {len(commands) - ran} found done by an earlier run) are in the "
        "JSON file beside this one.\n"
    )


@dataclass(frozen=True)
class Target:
    title: str  # the result file's heading
    help: str
    build: str  # "module:function" (log, work, profile[, results]) -> result dict, the stages and the scoring
    render: str  # "module:function" (result, profile) -> Markdown
    draws: bool = False  # build takes the results folder, for its figures
    all_seeds: bool = False  # trains every seed of the profile (Table 1); the others use the seed-0 checkpoints


TARGETS = {
    "table1": Target(
        "Table 1: hand-action prediction on unseen data (mm)",
        "Table 1: hand-action prediction (d_h-o, MPJPE, MWTE in mm) on OmniShare-Unseen and HOI4D, open loop.",
        "advdex_tables.table1:table1",
        "advdex_tables.table1:markdown",
        all_seeds=True,
    ),
    "tsne": Target(
        "Figure 4: t-SNE of z_t, without and with the GRL",
        "Figure 4: t-SNE panels of z_t in pretraining and post-training, without and with the GRL.",
        "advdex_tables.figure4:figure4",
        "advdex_tables.figure4:markdown",
        draws=True,
    ),
    "table2": Target(
        "Table 2: success rates on the seen tasks, unseen objects and environment (%)",
        "Table 2: closed-loop success on the five seen tasks, unseen objects and the unseen environment.",
        "advdex_tables.closed_loop:table2",
        "advdex_tables.closed_loop:table2_markdown",
    ),
    "table3": Target(
        "Table 3: success rates on the human-only tasks via co-training (%)",
        "Table 3: closed-loop success on the four human-only tasks after co-training.",
        "advdex_tables.closed_loop:table3",
        "advdex_tables.closed_loop:table3_markdown",
    ),
    "fewshot": Target(
        "Few-shot fine-tuning: grasp_single success at 0, 5 and 20 demonstrations (%)",
        "The few-shot figure: grasp_single success at 0, 5 and 20 DexH13 demonstrations.",
        "advdex_tables.closed_loop:fewshot",
        "advdex_tables.closed_loop:fewshot_markdown",
        draws=True,
    ),
}


def _function(path: str) -> Callable:
    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)


def run_target(
    name: str, profile_name: str, work: Path | None, results: Path | None, quiet: bool, seeds: str | None = None
) -> None:
    """Run the target's stages and scoring, then write ``<target>.json`` and ``<target>.md`` with the
    provenance; stdout gets their paths, and the figures'."""
    from advdex_tables import provenance

    target, profile = TARGETS[name], with_seeds(get_profile(profile_name), seeds)
    work = work or Path("out/tables") / profile.name
    results = results or Path("results") / profile.name
    started, log = time.time(), Log()
    try:
        build = _function(target.build)
        result = build(log, work, profile, results) if target.draws else build(log, work, profile)
    except CommandFailed as err:  # its own error line is above; the stages it finished stay for the next run
        fail(f"{name}: {err}; the finished stages are in {work}, and the next run starts after them")
        raise typer.Exit(EXIT_FAILED) from None
    seeds = [*profile.seeds] if target.all_seeds else [0]
    record = provenance.record(name, profile.name, seeds, log.commands, started)
    text = _function(target.render)(result, profile)
    if profile.name == "smoke":
        text = SMOKE_NOTE + "\n\n" + text
    results.mkdir(parents=True, exist_ok=True)
    paths = [write_json(results / f"{name}.json", {**result, "provenance": record})]
    paths.append(write_text(results / f"{name}.md", f"# {target.title}\n\n{text}{_provenance_markdown(record)}"))
    note(text, quiet=quiet)
    for path in paths + [Path(p) for p in result.get("figures", [])]:
        emit(str(path))


def _register(name: str) -> None:
    def command(
        profile: ProfileOption = "small",
        work: WorkOption = None,
        results: ResultsOption = None,
        quiet: QuietOption = False,
        seeds: SeedsOption = None,
    ) -> None:
        run_target(name, profile, work, results, quiet, seeds)

    app.command(name, help=TARGETS[name].help)(command)


for _name in TARGETS:
    _register(_name)


def main() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco: it picks its GL backend then
    run_cli(app)
