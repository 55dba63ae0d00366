"""The ``advdex-train`` command. Not built yet: it only says what is coming (see docs/advdex-train.md)."""

from __future__ import annotations

import typer

from advdex_common.cli import run_cli

app = typer.Typer(
    add_completion=False,
    help="Train the domain-adversarial VLM-DiT policy (JAAS action chunks, DiT action expert with AdaLN-Zero, gradient-reversal domain discriminator) on mixtures of JAAS stores.\n\nNOT BUILT YET: this command is a placeholder; planned usage: advdex-train [STORE...] [--mix STORE:WEIGHT ...] --recipe NAME [--stage pretrain|posttrain] [--steps N] [--out DIR]",
)


@app.callback(invoke_without_command=True)
def placeholder(ctx: typer.Context) -> None:
    """Say that the tool is not built yet."""
    if ctx.invoked_subcommand is None:
        typer.echo(ctx.get_help(), err=True)
        raise typer.Exit(2)


def main() -> None:
    run_cli(app)
