"""``hand-metrics``: hand-trajectory metrics of prediction stores and keypoint files (docs/hand-metrics.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from advdex_common.cli import EXIT_FAILED, emit, fail, note, paths_from_args_or_stdin, run_cli, stderr
from advdex_common.errors import InputError
from advdex_common.files import check_new, write_json
from hand_metrics.report import default_report_path, rich_baseline_table, rich_table, write_markdown, write_plot

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)


def _stem(source: str) -> str:
    return default_report_path(source).name.removesuffix(".metrics.json")


@app.command()
def hand_metrics(
    inputs: Annotated[
        list[str] | None,
        typer.Argument(help="prediction stores (.zarr, .zarr.zip, URL) or keypoint files (.npz); stdin when omitted"),
    ] = None,
    keypoints: Annotated[list[str] | None, typer.Option(help="a keypoint file (.npz); repeatable")] = None,
    names: Annotated[
        str | None, typer.Option(help="comma-separated row names, one per input (default: file stems)")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the JSON summary on stdout instead of a path")] = False,
    bootstrap: Annotated[int, typer.Option(min=0, help="bootstrap resamples for the 95% CIs (0: none)")] = 1000,
    seed: Annotated[int, typer.Option(help="seed of the bootstrap")] = 0,
    markdown: Annotated[Path | None, typer.Option(help="also write a Markdown table here")] = None,
    plot: Annotated[Path | None, typer.Option(help="also write the per-step and PCK curves here (.png)")] = None,
    out: Annotated[
        Path | None, typer.Option(help="the JSON report (default: <first input stem>.metrics.json beside it)")
    ] = None,
    overwrite: Annotated[bool, typer.Option(help="replace existing outputs")] = False,
    allow_invalid: Annotated[bool, typer.Option(help="exit 0 even when predictions contain NaN or Inf")] = False,
    quiet: Annotated[bool, typer.Option(help="no table or warnings on stderr")] = False,
) -> None:
    """d_h-o, MPJPE (abs / root-relative / PA), MWTE, joint-angle error and PCK-AUC of predicted hand trajectories,
    beside the hold-still baseline (the state repeated over the chunk) and the ratio model / baseline."""
    sources = list(keypoints or [])
    sources = (paths_from_args_or_stdin(inputs) if inputs or not sources else []) + sources
    labels = [n.strip() for n in names.split(",")] if names else [_stem(s) for s in sources]
    if len(labels) != len(sources):
        raise InputError(f"--names gives {len(labels)} name(s) for {len(sources)} input(s)")
    report = out if out is not None or as_json else default_report_path(sources[0])
    for path in (report, markdown, plot):
        check_new(path, overwrite)

    from hand_metrics.metrics import evaluate  # zarr and scipy: not imported for --help

    summaries = [evaluate(s, bootstrap=bootstrap, seed=seed, name=n) for s, n in zip(sources, labels, strict=True)]
    payload = summaries[0] if len(summaries) == 1 else summaries
    if report is not None:
        write_json(report, payload, overwrite)
    if markdown is not None:
        write_markdown(markdown, summaries, overwrite)
    if plot is not None:
        write_plot(plot, summaries, overwrite)
    if not quiet:
        console = stderr if stderr.is_terminal else Console(stderr=True, width=160)  # logs: no folded columns
        console.print(rich_table(summaries))
        compared = rich_baseline_table(summaries)
        if compared is not None:
            console.print(compared)
        for s in summaries:
            for key, reason in s["null_reasons"].items():
                note(f"warning: {s['name']}: {key} is null: {reason}")
    if as_json:
        print(json.dumps(payload), flush=True)
    else:
        emit(str(report))
    n_invalid = sum(s["n_invalid"] for s in summaries)
    if n_invalid and not allow_invalid:
        fail(f"{n_invalid} prediction(s) contain NaN or Inf (counted in n_invalid; pass --allow-invalid to accept)")
        raise typer.Exit(EXIT_FAILED)


def main() -> None:
    run_cli(app)
