"""The ``advdex-train`` command: train the policy on a store mixture (the default command), list the recipes,
export z_t features and draw their t-SNE figure."""

from __future__ import annotations

import json
import sys
from datetime import datetime
from enum import StrEnum
from importlib.metadata import version
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from advdex_common.cli import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    emit,
    fail,
    note,
    paths_from_args_or_stdin,
    run_cli,
    stderr,
)
from advdex_common.errors import InputError
from advdex_common.files import exists_error
from advdex_train.config import MixtureEntry, TrainConfig, parse_sets
from advdex_train.recipes import DEFAULT_RECIPE, RECIPES, Recipe, get_recipe

COMMANDS = ("train", "recipes", "features", "tsne")
# the settings a resumed run may change; everything else continues as saved
RESUMABLE = ("steps", "save_every", "eval_every", "log_every", "workers", "threads", "device")
D = TrainConfig()  # the defaults the help shows

app = typer.Typer(
    add_completion=False,
    help="Train the domain-adversarial VLM-DiT policy on mixtures of JAAS stores. "
    "`advdex-train STORE...` is short for `advdex-train train STORE...`; see docs/advdex-train.md.",
)


class Stage(StrEnum):
    pretrain = "pretrain"
    posttrain = "posttrain"


@app.command("train")
def train_command(
    stores: Annotated[list[str] | None, typer.Argument(help="stores (weight 1 each); else stdin, unless --mix")] = None,
    mix: Annotated[list[str] | None, typer.Option(help="STORE:WEIGHT, repeatable (e.g. glove.zarr:5)")] = None,
    recipe: Annotated[str | None, typer.Option(help=f"recipe name (default {DEFAULT_RECIPE}; see `recipes`)")] = None,
    stage: Annotated[Stage | None, typer.Option(help="pretrain (recipe's domains) or posttrain")] = None,
    init: Annotated[str | None, typer.Option(help="initialise from this checkpoint (post-training)")] = None,
    resume: Annotated[str | None, typer.Option(help="continue this checkpoint's run exactly")] = None,
    steps: Annotated[int | None, typer.Option(help=f"total optimisation steps; default {D.steps}")] = None,
    batch: Annotated[
        int | None, typer.Option(help=f"global batch size, split over processes; default {D.batch}")
    ] = None,
    lr: Annotated[float | None, typer.Option(help=f"learning rate of the action expert; default {D.lr}")] = None,
    adv_weight: Annotated[
        float | None, typer.Option(help=f"lambda = DANN schedule x this; default {D.adv_weight}, 0 in no-adv, *-style")
    ] = None,
    save_every: Annotated[int | None, typer.Option(help=f"checkpoint every N steps; default {D.save_every}")] = None,
    eval_every: Annotated[
        int | None, typer.Option(help=f"probe and held-out loss every N steps; default {D.eval_every}")
    ] = None,
    log_every: Annotated[int | None, typer.Option(help=f"metrics line every N steps; default {D.log_every}")] = None,
    seed: Annotated[int | None, typer.Option(help=f"seed of everything; default {D.seed}")] = None,
    device: Annotated[str | None, typer.Option(help=f"auto | cpu | cuda | cuda:N; default {D.device}")] = None,
    workers: Annotated[int | None, typer.Option(help=f"data-loader processes; default {D.workers}")] = None,
    threads: Annotated[
        int | None,
        typer.Option(
            help="torch threads of each training process; default OMP_NUM_THREADS if set, else the cores / "
            "the training processes on this machine (loader processes: 1 each)"
        ),
    ] = None,
    augment: Annotated[
        bool | None, typer.Option("--augment/--no-augment", help="image augmentation; default on")
    ] = None,
    sets: Annotated[list[str] | None, typer.Option("--set", help="policy.KEY=VALUE or train.KEY=VALUE")] = None,
    out: Annotated[str | None, typer.Option(help="checkpoint directory; default runs/<recipe>-<time>")] = None,
    overwrite: Annotated[bool, typer.Option(help="replace an existing --out")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress on stderr")] = False,
) -> None:
    """Train on a store mixture and print the checkpoint directory."""
    from advdex_train.loop import Diverged, train

    given = {
        "steps": steps,
        "batch": batch,
        "lr": lr,
        "adv_weight": adv_weight,
        "save_every": save_every,
        "eval_every": eval_every,
        "log_every": log_every,
        "seed": seed,
        "device": device,
        "workers": workers,
        "threads": threads,
        "augment": augment,
        "stage": stage.value if stage else None,
    }
    given = {k: v for k, v in given.items() if v is not None}
    if resume:
        fixed = {"STORE": stores, "--mix": mix, "--recipe": recipe, "--init": init, "--set": sets}
        fixed.update({f"--{k.replace('_', '-')}": v for k, v in given.items() if k not in RESUMABLE})
        run = _resumed_run(resume, out, {k: v for k, v in given.items() if k in RESUMABLE}, fixed, quiet)
    else:
        run = _fresh_run(stores, mix, recipe, init, given, parse_sets(sets or []), out, overwrite, quiet)
        if run.out.exists() and not overwrite:
            raise exists_error(run.out, f"--resume {run.out} to continue")
    try:
        outcome = train(run)
    except Diverged as err:
        fail(str(err))
        raise typer.Exit(EXIT_FAILED) from None
    if outcome.interrupted:
        note(
            f"interrupted at step {outcome.step}; checkpoint {outcome.checkpoint}; continue with --resume "
            f"{outcome.checkpoint}",
            quiet=quiet,
        )
        raise typer.Exit(EXIT_INTERRUPTED)
    if outcome.main:
        emit(str(outcome.checkpoint))


def _fresh_run(stores, mix, recipe_name, init, given, sets, out, overwrite, quiet):
    from advdex_train.loop import Run

    recipe = get_recipe(recipe_name or DEFAULT_RECIPE)
    if recipe.from_scratch and init:
        raise InputError(f"recipe {recipe.name} trains from random weights; it takes no --init (got {init})")
    if recipe.from_scratch and given.get("stage", "posttrain") != "posttrain":
        raise InputError(
            f"recipe {recipe.name} is the posttrain stage without pretraining, not --stage {given['stage']}"
        )
    entries = [MixtureEntry.parse(m) for m in mix or []]
    if stores or not entries:
        entries = [MixtureEntry(url) for url in paths_from_args_or_stdin(stores)] + entries
    train = TrainConfig.from_dict({**TrainConfig().to_dict(), **recipe.train, **sets["train"], **given})
    if train.stage == "posttrain" and not init and not recipe.from_scratch:
        note(
            "note: --stage posttrain without --init starts from random weights (the no-pretrain ablation)", quiet=quiet
        )
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return Run(
        recipe=recipe,
        train=train,
        policy={**recipe.policy, **sets["policy"]},
        mixture=entries,
        out=Path(out or f"runs/{recipe.name}-{stamp}"),
        init=init,
        quiet=quiet,
        extra={"advdex_train_version": version("advdex-train")},
    )


def _resumed_run(resume, out, given, fixed, quiet):
    from advdex_train.checkpointing import read_config
    from advdex_train.loop import Run

    changed = [name for name, value in fixed.items() if value]
    if changed:
        allowed = ", ".join(f"--{k.replace('_', '-')}" for k in RESUMABLE)
        raise InputError(f"--resume continues the saved run; {changed[0]} cannot be given (allowed: {allowed}, --out)")
    saved = read_config(resume)
    train = TrainConfig.from_dict({**saved["train"], **given})
    if train.steps <= saved["step"]:
        raise InputError(
            f"--resume {resume}: the checkpoint is at step {saved['step']}; --steps must exceed it (got {train.steps})"
        )
    mixture = [MixtureEntry(m["url"], m["weight"]) for m in saved["mixture"]]
    return Run(
        recipe=Recipe.from_dict(saved["recipe"]),
        train=train,
        policy=saved["policy"],
        mixture=mixture,
        out=Path(out or resume),
        init=saved.get("init"),
        resume=resume,
        quiet=quiet,
        extra={"advdex_train_version": version("advdex-train"), "resumed_from": str(resume)},
    )


@app.command("recipes")
def recipes_command(
    as_json: Annotated[bool, typer.Option("--json", help="print the recipes as JSON")] = False,
    quiet: Annotated[bool, typer.Option(help="no table on stderr, only the names on stdout")] = False,
) -> None:
    """List the recipes: the paper's model, its ablations and the -style baselines."""
    if as_json:
        print(json.dumps([r.to_dict() for r in RECIPES.values()], indent=1))
        return
    if not quiet:
        stderr.print(_recipes_table())
        for r in RECIPES.values():
            stderr.print(f"[bold]{r.name}[/bold]: {escape(r.description)}")
    for name in RECIPES:
        emit(name)


def _recipes_table() -> Table:
    table = Table(title="advdex-train recipes")
    for column in ("recipe", "pretrain domains", "adversary", "action head", "objective"):
        table.add_column(column, no_wrap=column == "recipe")
    for r in RECIPES.values():
        domains = "all" if r.domains is None else ", ".join(r.domains)
        domains += "".join(f" except {d}" for d in r.exclude)
        adversary = "monitor only" if r.train.get("adv_weight", 1) == 0 else "GRL + DANN"
        head, objective = r.policy.get("action_head", "dit"), r.policy.get("objective", "ddpm")
        table.add_row(r.name, "posttrain only" if r.from_scratch else domains, adversary, head, objective)
    return table


@app.command("features")
def features_command(
    stores: Annotated[list[str] | None, typer.Argument(help="stores; stdin when omitted")] = None,
    ckpt: Annotated[str, typer.Option(help="checkpoint directory (its EMA weights are used)")] = ...,
    out: Annotated[str, typer.Option(help="output FILE.npz")] = ...,
    per_store: Annotated[int, typer.Option(help="windows per store (all when it has fewer frames)")] = 512,
    seed: Annotated[int, typer.Option(help="seed of the window sample")] = 0,
    batch: Annotated[int, typer.Option(help="windows per forward pass")] = 64,
    device: Annotated[str, typer.Option(help="auto | cpu | cuda | cuda:N")] = "auto",
    overwrite: Annotated[bool, typer.Option(help="replace an existing --out")] = False,
) -> None:
    """Export the cognition tokens z_t of store windows with their domain labels to FILE.npz."""
    from advdex_train.features import export_features

    if per_store < 1 or batch < 1:
        raise InputError(f"--per-store and --batch must be positive, got {per_store} and {batch}")
    urls = paths_from_args_or_stdin(stores)
    emit(
        export_features(
            ckpt, urls, out, per_store=per_store, seed=seed, batch=batch, device=device, overwrite=overwrite
        )
    )


@app.command("tsne")
def tsne_command(
    features: Annotated[str | None, typer.Argument(help="FILE.npz from `features`; stdin when omitted")] = None,
    out: Annotated[str, typer.Option(help="output PLOT.png")] = ...,
    seed: Annotated[int, typer.Option(help="seed of t-SNE and of the probe's held-out split")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="print the numbers as JSON instead of the path")] = False,
    overwrite: Annotated[bool, typer.Option(help="replace an existing --out")] = False,
    quiet: Annotated[bool, typer.Option(help="no caption on stderr")] = False,
) -> None:
    """Draw the t-SNE figure of z_t coloured by domain; report the silhouette score and a held-out probe."""
    from advdex_train.features import caption, tsne_figure

    path = features or paths_from_args_or_stdin(None)[0]
    summary = tsne_figure(path, out, seed=seed, overwrite=overwrite)
    if as_json:
        print(json.dumps(summary))
        return
    note(f"{out}: {caption(summary)}", quiet=quiet)
    emit(summary["plot"])


def main() -> None:
    args = sys.argv[1:]
    if not args and sys.stdin.isatty():
        sys.argv.append("--help")
    elif not args or (args[0] not in COMMANDS and args[0] not in ("--help", "-h")):
        sys.argv.insert(1, "train")
    run_cli(app)
