"""Table 1 (``advdex-tables table1``): hand-action prediction on unseen data, open loop (docs/tables.md).

Every recipe is pretrained on the 5:4:1 mixture (glove, video, gripper) per seed; ``advdex-eval predict`` writes
its chunks over each evaluation split; ``hand_metrics.evaluate`` scores them. MPJPE and MWTE are over every
predicted chunk (the execution phase); d_h-o over each episode's *first* chunk (the chunk predicted at frame 0:
the approach), beside the initial distance of the hand it started from. The seeds' samples are pooled into one
evaluation, so a cell's 95% interval is hand-metrics' bootstrap over them; each seed's value is kept beside it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

import hand_metrics
from advdex_common.predictions import PredictionStore, open_predictions
from advdex_tables import ordering, paper
from advdex_tables.commands import Log
from advdex_tables.data import check_no_leakage, mixture_stores, split_stores
from advdex_tables.profiles import Profile
from advdex_tables.training import predict, train

ROWS = {"VITRA": "vitra-style", "w/o OmniShare": "no-omnishare", "w/o Adv": "no-adv", "Ours": "ours"}
METRICS = {"d_h-o": "d_ho_mm", "MPJPE": "mpjpe_mm", "MWTE": "mwte_mm"}
INITIAL = "d_h-o init"
# the per-sample arrays of a prediction store (docs/advdex-eval.md, "predict")
SAMPLE_ARRAYS = (
    "pred",
    "gt",
    "mask",
    "state",
    "sample_episode",
    "sample_frame",
    "object_points",
    "sample_task",
    "sample_domain",
)


def pretrained(log: Log, work: Path, profile: Profile, recipe: str, seed: int) -> Path:
    """The recipe pretrained on the mixture with this seed: one checkpoint every target shares."""
    mixture = mixture_stores(log, work, profile)
    return train(
        log, work / "runs" / f"pretrain-{recipe}-seed{seed}", recipe, mixture, profile, steps=profile.steps, seed=seed
    )


def first_chunks(store: PredictionStore) -> PredictionStore:
    """The samples predicted at each episode's frame 0."""
    keep = store.sample_frame == 0
    if not keep.any():
        raise AssertionError(f"{store.url}: no sample at frame 0; predict --every always includes it")
    return _take(store, keep)


def _take(store: PredictionStore, keep: np.ndarray) -> PredictionStore:
    return replace(store, **{a: None if getattr(store, a) is None else getattr(store, a)[keep] for a in SAMPLE_ARRAYS})


def pooled(stores: list[PredictionStore]) -> PredictionStore:
    """The samples of several prediction stores of one evaluation store (one per seed) as one."""
    if len(stores) == 1:
        return stores[0]
    joined = {
        a: None if getattr(stores[0], a) is None else np.concatenate([getattr(s, a) for s in stores])
        for a in SAMPLE_ARRAYS
    }
    return replace(stores[0], url=" + ".join(s.url for s in stores), **joined)


def hold_still(store: PredictionStore) -> PredictionStore:
    """The trivial prediction: the state repeated over the chunk (hand-metrics' baseline, as a row of its own)."""
    held = np.repeat(store.state[:, None], store.horizon, axis=1)
    return replace(store, url=f"hold still on {store.url}", pred=held)


def score(stores: list[PredictionStore], profile: Profile) -> dict:
    """A row's cells on one split: d_h-o (first chunks) and its initial distance, MPJPE and MWTE (all chunks),
    pooled over the seeds' stores, each with its interval and per-seed values."""

    def evaluate(store: PredictionStore) -> dict:
        return hand_metrics.evaluate(store, bootstrap=profile.bootstrap, seed=0)

    execution, approach = evaluate(pooled(stores)), evaluate(pooled([first_chunks(s) for s in stores]))
    seeds = [(evaluate(s), evaluate(first_chunks(s))) for s in stores] if len(stores) > 1 else [(execution, approach)]
    cells = {}
    for name, key in (*METRICS.items(), (INITIAL, "d_ho_init_mm")):
        which = 1 if key.startswith("d_ho") else 0
        summary = (execution, approach)[which]
        cells[name] = {
            "value": summary[key],
            "ci95": summary["ci95"][key],
            "per_seed": [pair[which][key] for pair in seeds],
            "n_samples": summary["n_samples"],
        }
    return cells


def table1(log: Log, work: Path, profile: Profile) -> dict:
    """Run (or find done) every stage and score the table: {rows, orderings, sentence}."""
    splits = split_stores(log, work, profile)
    check_no_leakage([store for store, _ in mixture_stores(log, work, profile)], splits)
    paths: dict[str, dict[str, list[Path]]] = {row: {split: [] for split in splits} for row in ROWS}
    for seed in profile.seeds:  # seed by seed: a run cut short has whole rows of its first seeds
        for row, recipe in ROWS.items():
            ckpt = pretrained(log, work, profile, recipe, seed)
            for split, store in splits.items():
                out = (
                    work
                    / "predictions"
                    / f"{recipe}-seed{seed}-{Path(store).name.removesuffix('.jaas.zarr')}.pred.zarr"
                )
                paths[row][split].append(predict(log, ckpt, store, out, profile))
    predictions = {
        row: {s: [open_predictions(str(p)) for p in ps] for s, ps in by_split.items()}
        for row, by_split in paths.items()
    }
    rows = {ordering.HOLD_STILL: {s: score([hold_still(p[0])], profile) for s, p in predictions["Ours"].items()}}
    rows |= {row: {s: score(p, profile) for s, p in by_split.items()} for row, by_split in predictions.items()}
    intervals = {
        r: {s: {m: tuple(c[m]["ci95"]) for m in METRICS} for s, c in by_split.items()} for r, by_split in rows.items()
    }
    checked = ordering.check(intervals)
    return {
        "rows": rows,
        "orderings": checked,
        "sentence": ordering.sentence(checked, list(splits)),
        "splits": {name: str(store) for name, store in splits.items()},
    }


def _cell(cell: dict) -> str:
    if cell["value"] is None:
        return "n/a"
    low, high = cell["ci95"] or (None, None)
    interval = f" [{low:.1f}, {high:.1f}]" if low is not None else ""
    return f"{cell['value']:.1f}{interval}"


def markdown(result: dict, profile: Profile) -> str:
    """The table in the paper's layout, the paper's numbers beside, the initial distances and the sentence."""
    splits = list(paper.TABLE1_INITIAL_DISTANCE)
    head = "| Method | " + " | ".join(f"{s} {m} (mm)" for s in splits for m in METRICS) + " |"
    lines = [head, "|---|" + "--:|" * (len(splits) * len(METRICS))]
    for row, by_split in result["rows"].items():
        ours = [_cell(by_split[s][m]) for s in splits for m in METRICS]
        theirs = paper.TABLE1.get(row)
        if theirs:
            ours = [f"{o} (paper {p})" for o, p in zip(ours, [v for s in splits for v in theirs[s]], strict=True)]
        lines.append(f"| {row} | " + " | ".join(ours) + " |")
    init = result["rows"]["Ours"]
    lines += [
        "",
        "Initial distance before prediction (the hand at frame 0 to the target's points): "
        + ", ".join(f"{s} {_cell(init[s][INITIAL])} mm (paper {paper.TABLE1_INITIAL_DISTANCE[s]})" for s in splits)
        + ".",
        "",
        result["sentence"],
    ]
    return "\n".join(lines) + "\n"
