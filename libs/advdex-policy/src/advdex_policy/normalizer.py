"""Per-slot z-score normalisation from a store's masked stats (the ``stats`` attribute, docs/store.md).

Slots with count 0 (never observed) are "unobserved": the model never sees or predicts them. A standard
deviation below STD_FLOOR (a slot that barely moves) is raised to it, so the slot is not blown up.
"""

from __future__ import annotations

import copy
import math

import torch
from torch import nn

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_DIM
from advdex_common.store.stats import STAT_KEYS

STD_FLOOR = 1e-2  # metres or radians


def check_stats(stats, where: str = "stats") -> None:
    """Raise InputError unless ``stats`` is a store stats dict of 108 slots with at least one observed."""
    if not isinstance(stats, dict):
        got = type(stats).__name__
        raise InputError(f"{where}: normalisation stats are required (a store's stats dict), got {got}")
    for key in ("mean", "std", "count"):
        values = stats.get(key)
        if not isinstance(values, list) or len(values) != JAAS_DIM:
            raise InputError(f"{where}: {key} must be a list of {JAAS_DIM} values, got {_describe(values)}")
    for j, (mean, std, count) in enumerate(zip(stats["mean"], stats["std"], stats["count"], strict=True)):
        if not isinstance(count, int) or count < 0:
            raise InputError(f"{where}: count[{j}] must be a non-negative integer, got {count!r}")
        if count and not all(isinstance(v, int | float) and math.isfinite(v) for v in (mean, std)):
            raise InputError(f"{where}: slot {j} has count {count} but mean {mean!r}, std {std!r}")
    if not any(stats["count"]):
        raise InputError(f"{where}: no slot was ever observed (every count is 0)")


def _describe(values) -> str:
    return f"{len(values)} values" if isinstance(values, list) else repr(type(values).__name__)


def combine_stats(stats_list: list[dict]) -> dict:
    """The stats of several stores taken together: count, mean, std (pooled variance), min and max are exact;
    q01 / q99 are the count-weighted means of the stores' quantiles (an approximation)."""
    for i, stats in enumerate(stats_list):
        check_stats(stats, f"stats[{i}]")
    out: dict[str, list] = {key: [None] * JAAS_DIM for key in STAT_KEYS}
    for j in range(JAAS_DIM):
        parts = [s for s in stats_list if s["count"][j]]
        n = sum(s["count"][j] for s in parts)
        out["count"][j] = n
        if not n:
            continue
        w = [s["count"][j] / n for s in parts]
        mean = sum(wi * s["mean"][j] for wi, s in zip(w, parts, strict=True))
        var = sum(wi * (s["std"][j] ** 2 + (s["mean"][j] - mean) ** 2) for wi, s in zip(w, parts, strict=True))
        out["mean"][j], out["std"][j] = mean, math.sqrt(var)
        out["min"][j] = min(s["min"][j] for s in parts)
        out["max"][j] = max(s["max"][j] for s in parts)
        for q in ("q01", "q99"):
            out[q][j] = sum(wi * s[q][j] for wi, s in zip(w, parts, strict=True))
    return out


def _moments(stats: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean, std) per slot, std floored at STD_FLOOR; 0 and 1 for unobserved slots."""
    pairs = [
        (m, max(s, STD_FLOOR)) if c else (0.0, 1.0)
        for m, s, c in zip(stats["mean"], stats["std"], stats["count"], strict=True)
    ]
    mean, std = torch.tensor(pairs, dtype=torch.float32).T
    return mean, std


class Normalizer(nn.Module):
    """``normalize`` / ``denormalize`` JAAS vectors; ``observed`` (108,) bool = the slots the stats saw.
    ``encode_chunk`` / ``decode_chunk``: action chunks as the model sees them, the values themselves or, with
    ``relative``, their offsets from the state, normalised by the stats' ``relative`` section (those offsets'
    masked stats, computed by the training tool).

    Its buffers are not part of the state dict: ``stats.json`` is the one source of the normalisation.
    """

    def __init__(self, stats: dict, relative: bool = False):
        super().__init__()
        check_stats(stats)
        self.stats, self.relative = copy.deepcopy(stats), relative
        observed = torch.tensor([c > 0 for c in stats["count"]])
        mean, std = _moments(stats)
        if relative:
            if "relative" not in stats:
                raise InputError(
                    "stats: a relative-chunk policy needs the stats' 'relative' section (the offsets' "
                    "stats), which these stats lack"
                )
            check_stats(stats["relative"], "stats.relative")
            chunk_mean, chunk_std = _moments(stats["relative"])
        else:
            chunk_mean, chunk_std = mean, std
        self.register_buffer("observed", observed, persistent=False)
        self.register_buffer("mean", mean, persistent=False)
        self.register_buffer("std", std, persistent=False)
        self.register_buffer("chunk_mean", chunk_mean, persistent=False)
        self.register_buffer("chunk_std", chunk_std, persistent=False)

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.std + self.mean

    def encode_chunk(self, chunk: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """(B, H, 108) JAAS chunk and its (B, 108) state -> the normalised chunk the model predicts."""
        offset = state[:, None] if self.relative else 0
        return (chunk - offset - self.chunk_mean) / self.chunk_std

    def decode_chunk(self, x: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """The inverse of ``encode_chunk``."""
        offset = state[:, None] if self.relative else 0
        return x * self.chunk_std + self.chunk_mean + offset
