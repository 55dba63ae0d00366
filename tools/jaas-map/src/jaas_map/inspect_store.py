"""``jaas-map inspect``: what a store holds, as a rich summary or JSON."""

from __future__ import annotations

from collections import Counter

import numpy as np
from rich.table import Table

from advdex_common import jaas
from advdex_common.store import JaasStore


def summarize(store: JaasStore) -> dict:
    """Episodes, frames, domains, tasks, per-slot mask coverage, stats and the optional streams of a store."""
    ends = store.episode_ends
    lengths = np.diff(np.concatenate([[0], ends]))
    frames_by = {"domains": Counter(), "tasks": Counter()}
    for key, labels in (("domains", store.domains), ("tasks", store.tasks)):
        for label, n in zip(labels, lengths, strict=True):
            frames_by[key][label] += int(n)
    mask = store.load("jaas_mask")
    coverage = mask.mean(axis=0) if len(mask) else np.zeros(jaas.JAAS_DIM)
    summary = {
        "url": store.url,
        "format": store.attrs["format"],
        "version": store.attrs["version"],
        "jaas_version": store.attrs["jaas_version"],
        "embodiment": store.embodiment,
        "fps": store.fps,
        "frame": store.frame,
        "episodes": store.n_episodes,
        "frames": store.n_frames,
        "episode_length": {"min": int(lengths.min()), "mean": float(lengths.mean()), "max": int(lengths.max())},
        "domains": {d: {"episodes": n, "frames": frames_by["domains"][d]} for d, n in Counter(store.domains).items()},
        "tasks": {t: {"episodes": n, "frames": frames_by["tasks"][t]} for t, n in Counter(store.tasks).items()},
        "instructions": sorted(set(store.instructions)),
        "image": list(store.arrays.image.shape[1:]) if store.has_images else None,
        "tactile": int(store.arrays.tactile.shape[1]) if store.has_tactile else None,
        "object_points": list(store.arrays.object_points.shape[1:]) if store.has_object_points else None,
        "object_pose": store.has_object_pose,
        "actions": "commanded" if store.has_actions else "next states",
        "native_dim": int(store.arrays.native.shape[1]),
        "episode_embodiments": dict(Counter(store.episode_embodiments)),
        "mask_coverage": {name: float(c) for name, c in zip(jaas.SLOT_NAMES, coverage, strict=True)},
        "stats": store.stats,
        "provenance": store.attrs.get("provenance", {}),
        "notes": store.attrs.get("provenance", {}).get("notes", []),
    }
    return summary


def coverage_table(summary: dict) -> Table:
    """Per hand and joint group, the share of frames whose slots are active."""
    table = Table(title="mask coverage (share of frames, mean over a group's slots)")
    table.add_column("group")
    for hand in jaas.HANDS:
        table.add_column(hand, justify="right")
    groups = ["wrist.t", "wrist.r6d", *jaas.JOINTS]
    cover = summary["mask_coverage"]
    for group in groups:
        cells = []
        for hand in jaas.HANDS:
            values = [v for k, v in cover.items() if k.startswith(f"{hand}.{group}.")]
            cells.append(f"{np.mean(values):.2f}")
        table.add_row(group, *cells)
    return table


def overview_table(summary: dict) -> Table:
    table = Table(title=f"JAAS store {summary['url']}", show_header=False)
    table.add_column("key", style="bold")
    table.add_column("value")
    length = summary["episode_length"]
    rows = [
        ("format", f"{summary['format']} v{summary['version']}, JAAS v{summary['jaas_version']}"),
        ("embodiment", f"{summary['embodiment']} (native width {summary['native_dim']})"),
        ("frame / fps", f"{summary['frame']} / {summary['fps']:g}"),
        ("episodes / frames", f"{summary['episodes']} / {summary['frames']}"),
        ("episode length", f"min {length['min']}, mean {length['mean']:.1f}, max {length['max']}"),
        ("domains", ", ".join(f"{d} ({v['episodes']} ep)" for d, v in summary["domains"].items())),
        ("tasks", ", ".join(f"{t} ({v['episodes']} ep)" for t, v in summary["tasks"].items())),
        ("instructions", "; ".join(summary["instructions"][:5]) + (" ..." if len(summary["instructions"]) > 5 else "")),
        ("image", "x".join(map(str, summary["image"])) if summary["image"] else "none"),
        ("tactile", str(summary["tactile"]) if summary["tactile"] else "none"),
        ("object points", "x".join(map(str, summary["object_points"])) if summary["object_points"] else "none"),
        ("object pose", "yes" if summary["object_pose"] else "no"),
        ("actions", summary["actions"]),
        *(("note", text) for text in summary["notes"]),
    ]
    for key, value in rows:
        table.add_row(key, value)
    return table


def stats_table(summary: dict) -> Table:
    """Masked statistics of the active slots, grouped like the coverage table."""
    stats = summary["stats"]
    table = Table(title="statistics of active slots (masked)")
    for column in ("slot", "mean", "std", "min", "max", "count"):
        table.add_column(column, justify="right" if column != "slot" else "left")
    for i, name in enumerate(jaas.SLOT_NAMES):
        if stats["count"][i]:
            table.add_row(name, *(f"{stats[k][i]:.3f}" for k in ("mean", "std", "min", "max")), str(stats["count"][i]))
    return table
