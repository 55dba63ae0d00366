"""The ``advdex-eval`` command. Not built yet: it only says what is coming (see docs/advdex-eval.md)."""

from __future__ import annotations

import typer

from advdex_common.cli import run_cli

app = typer.Typer(
    add_completion=False,
    help=(
        "Run MuJoCo DexH13 task trials with success rates, and generate the simulated human, DexH13 and gripper "
        "demonstrations the policy learns from.\n\nNOT BUILT YET: this command is a placeholder; planned usage: "
        "advdex-eval trials --policy scripted|CKPT ... ; "
        "advdex-eval demos --embodiment human|dexh13|gripper --task T -n N --out DIR"
    ),
)


@app.callback(invoke_without_command=True)
def placeholder(ctx: typer.Context) -> None:
    """Say that the tool is not built yet."""
    if ctx.invoked_subcommand is None:
        typer.echo(ctx.get_help(), err=True)
        raise typer.Exit(2)


def main() -> None:
    run_cli(app)
