"""Reports of the summaries: the JSON file, the rich table, the Markdown table and the plot, written atomically."""

from __future__ import annotations

from pathlib import Path

from rich.table import Table

from advdex_common.files import write_atomic

# (key, column title, format) of the tables; mm to 0.1 as in the paper, radians and AUC to 0.001
COLUMNS = (
    ("d_ho_mm", "d_h-o", "{:.1f}"),
    ("d_ho_init_mm", "d_h-o init", "{:.1f}"),
    ("mpjpe_mm", "MPJPE", "{:.1f}"),
    ("mpjpe_ra_mm", "MPJPE-RA", "{:.1f}"),
    ("pa_mpjpe_mm", "PA-MPJPE", "{:.1f}"),
    ("mwte_mm", "MWTE", "{:.1f}"),
    ("mwte_step1_mm", "MWTE t+1", "{:.1f}"),
    ("joint_angle_err_rad", "joint (rad)", "{:.3f}"),
    ("auc_0_50", "AUC", "{:.3f}"),
    ("auc_0_50_pa", "PA-AUC", "{:.3f}"),
)
ARROWS = {"d_ho_init_mm": ""} | {key: " ↑" for key in ("auc_0_50", "auc_0_50_pa")}  # the rest: " ↓"
BASELINE_TITLE = "model vs. holding still"
BASELINE_NOTE = "ratio = model / hold still: below 1 the model beats holding still (above 1 for ↑)"
BASELINE_HEADER = ("method", "metric", "model", "hold still", "ratio")


def default_report_path(source: str) -> Path:
    """``<stem>.metrics.json`` beside a local input; in the working directory for a URL."""
    name = source.rstrip("/").rsplit("/", 1)[-1]
    for suffix in (".zarr.zip", ".zarr", ".npz", ".zip"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    parent = Path(".") if "://" in source else Path(source.rstrip("/")).parent
    return parent / f"{name}.metrics.json"


def _format(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else fmt.format(value)


def _cell(summary: dict, key: str, fmt: str, ci: bool) -> str:
    low_high = summary["ci95"].get(key)
    if not ci or low_high is None:
        return _format(summary[key], fmt)
    return f"{fmt.format(summary[key])} [{fmt.format(low_high[0])}, {fmt.format(low_high[1])}]"


def _baseline_rows(summaries: list[dict]) -> list[list[str]]:
    """Per input with a baseline and per compared metric: method, metric, model, hold still, ratio."""
    rows = []
    for s in summaries:
        ratios = s["ratio_to_baseline"] or {}
        for key, title, fmt in COLUMNS:
            if key in ratios:
                cells = [_format(s[key], fmt), _format(s["baseline"][key], fmt), _format(ratios[key], "{:.2f}")]
                rows.append([s["name"], f"{title}{ARROWS.get(key, ' ↓')}", *cells])
    return rows


def rich_table(summaries: list[dict]) -> Table:
    """The headline numbers, one row per input (the 95% CIs are in the JSON and the Markdown table)."""
    table = Table(
        title="hand-metrics (mm; joint angles in rad; AUC of PCK 0-50 mm)",
        caption="95% CIs: see the JSON or --markdown",
    )
    for title in ("method", *(c[1] for c in COLUMNS), "n", "invalid"):
        table.add_column(title, justify="left" if title == "method" else "right", no_wrap=True)
    for s in summaries:
        cells = [_cell(s, key, fmt, ci=False) for key, _, fmt in COLUMNS]
        table.add_row(s["name"], *cells, str(s["n_samples"]), str(s["n_invalid"]))
    return table


def rich_baseline_table(summaries: list[dict]) -> Table | None:
    """The model beside the hold-still baseline, with their ratio; None when no input has a baseline."""
    rows = _baseline_rows(summaries)
    if not rows:
        return None
    table = Table(title=BASELINE_TITLE, caption=BASELINE_NOTE)
    for title in BASELINE_HEADER:
        table.add_column(title, justify="left" if title in ("method", "metric") else "right", no_wrap=True)
    for row in rows:
        table.add_row(*row)
    return table


def _markdown_row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _markdown_lines(header: list[str], rows: list[list[str]], text_columns: int) -> list[str]:
    """A Markdown table: the first ``text_columns`` columns left-aligned, the numbers centred."""
    rule = "|" + "|".join(["---"] * text_columns + [":-:"] * (len(header) - text_columns)) + "|"
    return [_markdown_row(header), rule, *map(_markdown_row, rows)]


def markdown_table(summaries: list[dict]) -> str:
    """A Markdown table of the headline numbers (arrows: lower / higher is better), CI in brackets; then the
    model beside the hold-still baseline where an input has one."""
    header = ["Method", *(f"{title}{ARROWS.get(key, ' ↓')}" for key, title, _ in COLUMNS), "n"]
    rows = [
        [s["name"], *(_cell(s, key, fmt, ci=True) for key, _, fmt in COLUMNS), str(s["n_samples"])] for s in summaries
    ]
    lines = _markdown_lines(header, rows, text_columns=1)
    compared = _baseline_rows(summaries)
    if compared:
        lines += [
            "",
            f"{BASELINE_TITLE}; {BASELINE_NOTE}:",
            "",
            *_markdown_lines(list(BASELINE_HEADER), compared, text_columns=2),
        ]
    return "\n".join(lines) + "\n"


def write_markdown(path: Path, summaries: list[dict], overwrite: bool) -> Path:
    return write_atomic(path, lambda tmp: tmp.write_text(markdown_table(summaries)), overwrite)


def _floats(values: list) -> list[float]:
    return [float("nan") if v is None else v for v in values]


def write_plot(path: Path, summaries: list[dict], overwrite: bool) -> Path:
    """Per-step MPJPE / MWTE curves and the PCK curves (absolute and Procrustes-aligned) of every input."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (steps, pck) = plt.subplots(1, 2, figsize=(11, 4))
    for s, color in zip(summaries, plt.rcParams["axes.prop_cycle"].by_key()["color"] * 10, strict=False):
        horizon = range(1, len(s["per_step"]) + 1)
        steps.plot(horizon, _floats(s["per_step"]), "-o", ms=3, color=color, label=f"{s['name']} MPJPE")
        steps.plot(horizon, _floats(s["per_step_mwte"]), "--", color=color, label=f"{s['name']} MWTE")
        for curve, style, label in (("abs", "-", "abs"), ("pa", "--", "PA")):
            pck.plot(
                s["pck"]["thresholds_mm"], _floats(s["pck"][curve]), style, color=color, label=f"{s['name']} {label}"
            )
    steps.set(xlabel="horizon step (t+k)", ylabel="error (mm)", title="error per horizon step")
    pck.set(xlabel="threshold (mm)", ylabel="PCK", title="PCK of the 21 keypoints", ylim=(0, 1.01))
    for ax in (steps, pck):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    try:
        image_format = path.suffix.lstrip(".") or "png"
        return write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=120, format=image_format), overwrite)
    finally:
        plt.close(fig)
