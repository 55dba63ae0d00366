"""``advdex-train features``: export the cognition tokens z_t of store windows with their domain labels; and
``advdex-train tsne``: the paper's t-SNE figure of them, with the silhouette score and a held-out probe."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from advdex_common.errors import InputError
from advdex_common.files import check_new, write_atomic, write_npz
from advdex_common.loaders import load_npz
from advdex_policy import load_checkpoint
from advdex_policy.device import pick_device
from advdex_train.config import MixtureEntry
from advdex_train.data import read_windows
from advdex_train.diagnostics import linear_probe, silhouette, single_threaded
from advdex_train.mixture import open_mixture

FEATURE_KEYS = ("z", "domain", "domain_names", "store", "episode", "frame")
TSNE_MAX_POINTS = 3000  # t-SNE runs on a seeded subsample beyond this (the probe and silhouette use every point)
HELDOUT_FRACTION = 0.3  # share of (store, episode) groups the tsne command's probe is scored on


def export_features(
    ckpt: str, urls: list[str], out: str, *, per_store: int, seed: int, batch: int, device: str, overwrite: bool
) -> str:
    """Encode up to ``per_store`` windows of each store (all of them when it has fewer frames; otherwise frames
    drawn uniformly without replacement, seeded) with the checkpoint's EMA weights; write FILE.npz atomically."""
    target = Path(out)
    check_new(target, overwrite)
    model = load_checkpoint(ckpt, use_ema=True).to(pick_device(device)).eval()
    config = model.config
    mixture = open_mixture(
        [MixtureEntry(u) for u in urls],
        horizon=config.horizon,
        val_fraction=0,
        seed=seed,
        keep_domain=lambda _: True,
        needs_images=True,
    )
    rng = np.random.default_rng(seed)
    meta = []  # (store, episode, frame) per window, sorted by store
    for k, source in enumerate(mixture.sources):
        rows = np.sort(rng.permutation(source.store.n_frames)[:per_store])
        episodes = np.searchsorted(source.store.episode_ends, rows, side="right")
        meta.append(np.stack([np.full_like(rows, k), episodes, rows - source.rows(episodes, 0 * rows)], 1))
    meta = np.concatenate(meta)
    device = next(model.parameters()).device
    z = []
    with torch.inference_mode():
        for start in range(0, len(meta), batch):
            chunk = meta[start : start + batch]
            picks = [(k, chunk[chunk[:, 0] == k, 1:]) for k in np.unique(chunk[:, 0])]
            windows = read_windows(mixture, picks, config.image_size)
            z.append(model.encode(windows["image"].to(device), windows["instruction"]).float().cpu())
    arrays = {
        "z": torch.cat(z).numpy(),
        "domain": np.array([mixture.sources[k].domain_ids[e] for k, e, _ in meta], np.int64),
        "domain_names": np.array(mixture.domains),
        "store": meta[:, 0],
        "episode": meta[:, 1],
        "frame": meta[:, 2],
        "stores": np.array([s.store.url for s in mixture.sources]),
        "checkpoint": np.array(str(ckpt)),
    }
    write_npz(target, arrays)
    return str(target)


def load_features(path: str) -> dict[str, np.ndarray]:
    """A FILE.npz from ``export_features`` (read without pickle), checked."""
    data = load_npz(path)
    missing = [key for key in FEATURE_KEYS if key not in data]
    if missing:
        raise InputError(f"{path}: missing {', '.join(missing)}; expected the output of advdex-train features")
    if data["z"].ndim != 2 or len(data["z"]) != len(data["domain"]):
        raise InputError(f"{path}: z has shape {data['z'].shape}, expected (M, C) with M = {len(data['domain'])}")
    return data


def tsne_figure(path: str, out: str, *, seed: int, overwrite: bool) -> dict:
    """Draw the t-SNE figure of a features file to PNG (atomically); return the silhouette score of the domains
    on z and a linear probe's balanced accuracy on held-out (store, episode) groups."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.manifold import TSNE
    from sklearn.model_selection import GroupShuffleSplit

    target = Path(out)
    check_new(target, overwrite)
    data = load_features(path)
    z, domain, names = data["z"].astype(np.float64), data["domain"], [str(n) for n in data["domain_names"]]
    if len(z) < 5:
        raise InputError(f"{path}: {len(z)} feature vectors; t-SNE needs at least 5")
    groups = data["store"] * (int(data["episode"].max()) + 1) + data["episode"]
    probe = None
    if len(np.unique(groups)) >= 2:
        split = GroupShuffleSplit(n_splits=1, test_size=HELDOUT_FRACTION, random_state=seed)
        train, test = next(split.split(z, domain, groups))
        probe = linear_probe(z[train], domain[train], z[test], domain[test], groups[test], seed)
    summary = {
        "plot": str(target),
        "points": len(z),
        "silhouette": silhouette(z, domain, seed=seed),
        "probe_balanced_accuracy": probe.balanced_accuracy if probe else None,
        "probe_chance": probe.chance if probe else None,
        "probe_ci_low": probe.ci_low if probe else None,
        "probe_ci_high": probe.ci_high if probe else None,
        "probe_n_heldout_episodes": probe.n_heldout_episodes if probe else None,
        "proxy_a_distance": probe.proxy_a_distance if probe else None,
    }
    shown = np.random.default_rng(seed).permutation(len(z))[:TSNE_MAX_POINTS]
    perplexity = float(min(30.0, max(2.0, (len(shown) - 1) / 3)))
    with single_threaded():
        xy = TSNE(2, perplexity=perplexity, init="pca", random_state=seed).fit_transform(z[shown])
    fig, ax = plt.subplots(figsize=(5, 5), dpi=150)
    for k, name in enumerate(names):
        sel = domain[shown] == k
        if sel.any():
            ax.scatter(xy[sel, 0], xy[sel, 1], s=6, alpha=0.7, label=name)
    ax.set_xticks([]), ax.set_yticks([])
    ax.legend(markerscale=3, fontsize=8)
    ax.set_title(f"t-SNE of z_t: {caption(summary)}", fontsize=8)
    fig.tight_layout()
    write_atomic(target, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)
    return summary


def caption(summary: dict) -> str:
    """'silhouette 0.12, held-out probe 0.61 (chance 0.25, 95% 0.48-0.72 over 9 episodes)', with n/a where a
    number is undefined."""
    sil = "n/a" if summary["silhouette"] is None else f"{summary['silhouette']:.3f}"
    acc = summary["probe_balanced_accuracy"]
    probe = "n/a" if acc is None else f"{acc:.3f} (chance {summary['probe_chance']:.3f}{interval(summary)})"
    return f"silhouette {sil}, held-out probe balanced accuracy {probe}"


def interval(summary: dict) -> str:
    if summary["probe_ci_low"] is None:
        return ""
    low, high, n = (summary[f"probe_{key}"] for key in ("ci_low", "ci_high", "n_heldout_episodes"))
    return f", 95% {low:.3f}-{high:.3f} over {n} episodes"
