"""Figure 4 (``advdex-tables tsne``): z_t during pretraining and post-training, without and with the GRL.

(a) no-adv and (b) ours pretrained on the mixture (Table 1's seed-0 checkpoints), their features over the
mixture's stores; (c) no-adv and (d) ours post-trained from them on DexH13 demonstrations beside the glove store
(1:1, so that the adversary has two domains to blur), their features over those two stores. Each panel is
``advdex-train tsne``'s PNG, with its silhouette score and held-out probe (95% interval over episodes)."""

from __future__ import annotations

import json
from pathlib import Path

from advdex_common.files import write_atomic
from advdex_tables.commands import Log, options
from advdex_tables.data import Source, build_store, mixture_stores
from advdex_tables.profiles import Profile
from advdex_tables.table1 import pretrained
from advdex_tables.training import train

PANELS = {  # panel -> (stage, recipe)
    "a": ("pretraining", "no-adv"),
    "b": ("pretraining", "ours"),
    "c": ("post-training", "no-adv"),
    "d": ("post-training", "ours"),
}
ROBOT = Source("dexh13-grasp_single", "dexh13", "grasp_single", seed=5)
# what each panel reports from `advdex-train tsne --json`
NUMBERS = ("silhouette", "probe_balanced_accuracy", "probe_chance", "probe_ci_low", "probe_ci_high")
NUMBERS += ("probe_n_heldout_episodes", "points")


def figure4(log: Log, work: Path, profile: Profile, results: Path) -> dict:
    """Run (or find done) the stages of the four panels, draw them into ``results``: {panels, figures}."""
    mixture = mixture_stores(log, work, profile)
    glove = mixture[0][0]
    robot = build_store(log, work, ROBOT, profile.robot_demos, profile.image_size)
    panels = {}
    for panel, (stage, recipe) in PANELS.items():
        ckpt = pretrained(log, work, profile, recipe, seed=0)
        stores = [store for store, _ in mixture]
        if stage == "post-training":
            post = work / "runs" / f"posttrain-{recipe}-figure4"
            ckpt = train(log, post, recipe, [(robot, 1), (glove, 1)], profile, steps=profile.posttrain_steps, init=ckpt)
            stores = [robot, glove]
        features = work / "features" / f"figure4-{panel}.npz"
        fields = options(ckpt=ckpt, out=features, per_store=profile.features, seed=0)
        log.stage(features, ["advdex-train", "features", *map(str, stores), *fields, "--overwrite"])
        plot = results / f"figure4-{panel}.png"
        numbers = work / "features" / f"figure4-{panel}.tsne.json"
        command = ["advdex-train", "tsne", str(features), "--out", str(plot), "--seed", "0", "--json", "--overwrite"]
        log.output(numbers, command, done=lambda numbers, plot=plot: numbers.exists() and plot.exists())
        summary = json.loads(numbers.read_text())
        panels[panel] = {
            "stage": stage,
            "recipe": recipe,
            "grl": recipe == "ours",
            "checkpoint": str(ckpt),
            "stores": [str(s) for s in stores],
            "plot": str(plot),
            **{key: summary[key] for key in NUMBERS},
        }
    figure = results / "figure4.png"
    compose(panels, figure)
    return {"panels": panels, "figures": [str(figure), *(p["plot"] for p in panels.values())]}


def caption(panel: str, p: dict) -> str:
    sil = "n/a" if p["silhouette"] is None else f"{p['silhouette']:.2f}"
    if p["probe_balanced_accuracy"] is None:
        probe = "n/a"
    else:
        probe = f"{p['probe_balanced_accuracy']:.2f} (chance {p['probe_chance']:.2f}"
        if p["probe_ci_low"] is not None:
            probe += f", 95% {p['probe_ci_low']:.2f}-{p['probe_ci_high']:.2f}, {p['probe_n_heldout_episodes']} ep."
        probe += ")"
    grl = "with" if p["grl"] else "without"
    return f"({panel}) {p['stage']}, {grl} GRL\nsilhouette {sil}; held-out probe {probe}"


def compose(panels: dict, out: Path) -> None:
    """The four panels side by side in one PNG, each captioned with its numbers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels), 5.2), dpi=120)
    for ax, (name, p) in zip(axes, panels.items(), strict=True):
        ax.imshow(mpimg.imread(p["plot"]))
        ax.set_axis_off()
        ax.set_title(caption(name, p), fontsize=8)
    fig.tight_layout()
    write_atomic(out, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def markdown(result: dict, profile: Profile) -> str:
    """One row per panel: its silhouette and held-out probe with the probe's interval, and the plot's file."""
    lines = [
        "| panel | stage | GRL | silhouette | held-out probe balanced accuracy (chance) | 95% over episodes | plot |",
        "|---|---|---|--:|--:|--:|---|",
    ]
    for name, p in result["panels"].items():
        interval = "n/a"
        if p["probe_ci_low"] is not None:
            interval = (
                f"{_number(p['probe_ci_low'])}-{_number(p['probe_ci_high'])} ({p['probe_n_heldout_episodes']} episodes)"
            )
        probe = f"{_number(p['probe_balanced_accuracy'])} ({_number(p['probe_chance'])})"
        cells = [f"({name})", p["stage"], "with" if p["grl"] else "without", _number(p["silhouette"]), probe, interval]
        lines.append("| " + " | ".join([*cells, Path(p["plot"]).name]) + " |")
    lines += [
        "",
        "The paper's Figure 4 shows separate clusters without the GRL (a, c) and more overlap with it (b, d); it "
        "gives no numbers. A lower silhouette and a probe nearer chance mean less domain information in z_t.",
    ]
    return "\n".join(lines) + "\n"
