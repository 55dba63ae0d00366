"""The simulated data of every target: demonstrations recorded by ``advdex-eval demos`` and converted by
``jaas-map``, one store per source, and the paper's leakage rule checked on what was written."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from advdex_common.store import open_store
from advdex_common.store.origin import SimOrigin
from advdex_eval.tasks.objects import GRASP_SETS
from advdex_tables.commands import Log, options
from advdex_tables.profiles import Profile


@dataclass(frozen=True)
class Source:
    """One store of simulated demonstrations: who demonstrates which task, where, with which labels."""

    name: str
    embodiment: str
    task: str
    labels: str = "glove"
    objects: str = "seen"
    env: str = "default"
    seed: int = 0


# the pretraining mixture: glove (OmniShare), video (VITRA-1M) and gripper (Open X-Embodiment), sampled 5:4:1
MIXTURE = (
    (Source("glove", "mano", "grasp_single"), 5),
    (Source("video", "mano", "grasp_single", labels="video", seed=1), 4),
    (Source("gripper", "gripper", "grasp_single", seed=2), 1),
)
# Table 1's evaluation splits: novel object categories (glove), a new environment, camera and hand (video labels)
SPLITS = {
    "OmniShare-Unseen": Source("omnishare", "mano", "grasp_single", objects="omnishare", seed=3),
    "HOI4D": Source("hoi4d", "mano", "grasp_single", labels="video", env="hoi4d", seed=4),
}


def demos_command(source: Source, n: int, image_size: int, out: Path) -> list[str]:
    fields = dict(embodiment=source.embodiment, task=source.task, labels=source.labels, objects=source.objects)
    fields |= dict(env=source.env, seed=source.seed, image_size=image_size, workers=0, out=out)
    return ["advdex-eval", "demos", "-n", str(n), *options(**fields), "--overwrite", "--quiet"]


def build_store(log: Log, work: Path, source: Source, n: int, image_size: int) -> Path:
    """The source's store of ``n`` demonstrations, two stages: the demos' folder, then its JAAS store."""
    folder = work / "demos" / f"{source.name}-{n}"
    log.stage(folder / "demos.json", demos_command(source, n, image_size, folder), done=_complete)
    store = work / "stores" / f"{source.name}-{n}.jaas.zarr"
    command = ["jaas-map", "convert", "--from", source.embodiment, str(folder), "--out", str(store)]  # same names
    return log.stage(store, [*command, "--overwrite", "--quiet"])


def _complete(summary: Path) -> bool:
    """A demos run is done when its demos.json says all N succeeded (an incomplete one exits 1 and is rerun)."""
    return summary.exists() and json.loads(summary.read_text())["complete"]


def mixture_stores(log: Log, work: Path, profile: Profile) -> list[tuple[Path, int]]:
    """(store, weight) of the pretraining mixture."""
    return [(build_store(log, work, s, profile.demos, profile.image_size), w) for s, w in MIXTURE]


def split_stores(log: Log, work: Path, profile: Profile) -> dict[str, Path]:
    """Table 1's evaluation stores, by split name; checked against the mixture by ``check_no_leakage``."""
    return {name: build_store(log, work, s, profile.demos, profile.image_size) for name, s in SPLITS.items()}


def variants(store: Path) -> set[str]:
    """The task variants the store's episodes were recorded in (their simulated origins)."""
    parsed = [SimOrigin.parse(o) for o in open_store(str(store)).origins]
    if any(o is None for o in parsed):
        raise AssertionError(f"{store}: an episode has no simulated origin; the leakage rule cannot be checked")
    return {o.variant for o in parsed}


def check_no_leakage(training: list[Path], evaluation: dict[str, Path]) -> None:
    """The paper's leakage rule: the evaluation splits' objects and environments never train. Every training
    episode's variant differs from every evaluation episode's, and no object of an evaluation split's grasp set
    is in a training variant's. An AssertionError (an internal error, exit 70) if not: the data stages are wrong."""
    seen = set().union(*(variants(s) for s in training))
    for name, store in evaluation.items():
        held = variants(store)
        if held & seen:
            raise AssertionError(f"leakage: {name} ({store}) has variant(s) {sorted(held & seen)} that train")
        objects = {o.key for v in held if v in GRASP_SETS for o in GRASP_SETS[v]}
        trained = {o.key for v in seen if v in GRASP_SETS for o in GRASP_SETS[v]}
        if objects & trained:
            raise AssertionError(f"leakage: {name}'s objects {sorted(objects & trained)} are in the training data")
