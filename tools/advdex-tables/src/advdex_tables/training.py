"""Training stages: a recipe on a mixture, to a checkpoint that is done when it holds its last step. A killed
run that saved a checkpoint goes on with ``advdex-train --resume``; one killed before its first save starts
again."""

from __future__ import annotations

import json
from pathlib import Path

from advdex_tables.commands import Log, options
from advdex_tables.profiles import Profile


def mix_args(stores: list[tuple[Path, int]]) -> list[str]:
    return [arg for store, weight in stores for arg in ("--mix", f"{store}:{weight}")]


def saved_step(ckpt: Path) -> int | None:
    """The step of the checkpoint at ``ckpt``, None when there is none."""
    try:
        return int(json.loads((ckpt / "config.json").read_text())["step"])
    except FileNotFoundError:
        return None


def train(
    log: Log,
    ckpt: Path,
    recipe: str,
    stores: list[tuple[Path, int]],
    profile: Profile,
    *,
    steps: int,
    seed: int = 0,
    init: Path | None = None,
) -> Path:
    """``advdex-train train`` of ``recipe`` on ``stores`` (store, weight) for ``steps`` steps into ``ckpt``;
    ``init``: post-training from that checkpoint (``--stage posttrain``)."""
    save = max(1, steps // 4)  # a killed run loses at most a quarter
    fields = dict(recipe=recipe, steps=steps, batch=profile.batch, seed=seed, workers=0, save_every=save)
    fields |= dict(eval_every=steps, log_every=max(1, steps // 20))
    if init is not None:
        fields |= dict(stage="posttrain", init=init)
    command = ["advdex-train", "train", *mix_args(stores), *options(**fields), *profile.sets()]
    command += [*options(out=ckpt), "--overwrite", "--quiet"]
    step = saved_step(ckpt)
    if step is None or step >= steps:
        log.run(command, skip=step is not None)
    else:
        log.run(["advdex-train", "train", *options(resume=ckpt, steps=steps, workers=0), "--quiet"])
    return ckpt


def predict(log: Log, ckpt: Path, store: Path, out: Path, profile: Profile) -> Path:
    """``advdex-eval predict``: the checkpoint's chunks at every ``profile.every``-th frame of the store (frame 0,
    each episode's first chunk, always among them)."""
    command = ["advdex-eval", "predict", str(store), *options(ckpt=ckpt, every=profile.every, seed=0, out=out)]
    return log.stage(out, [*command, "--overwrite", "--quiet"])
