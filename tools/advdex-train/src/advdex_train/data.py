"""Training batches: the mixture sampler (store by weight, episode uniformly within the store, frame uniformly
within the episode), batch-wise window and image reads, image augmentation and the data loader.

Batch k of rank r is a pure function of (seed, r, k): its draws come from ``numpy.random.default_rng([seed, r,
k])``. So a resumed run sees exactly the batches the uninterrupted run would have seen, for any worker count.
"""

from __future__ import annotations

import signal

import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader, Dataset

from advdex_train.mixture import Mixture

SHIFT_FRACTION = 1 / 24  # random shift of up to 4 px at 96 px (DrQ-style pad-and-crop)
LOWDIM = ("state", "state_mask", "history", "history_mask", "action", "action_mask", "is_pad")
JITTER = 0.2  # brightness, contrast and saturation factors drawn from [1 - JITTER, 1 + JITTER]


def draw(mixture: Mixture, n: int, rng: np.random.Generator, split: str = "train") -> list[tuple[int, np.ndarray]]:
    """``n`` window picks: per source index, an (m, 2) array of (episode, frame)."""
    which = rng.choice(len(mixture.sources), size=n, p=mixture.weights)
    picks = []
    for k, source in enumerate(mixture.sources):
        m = int((which == k).sum())
        episodes = getattr(source, split)
        if m == 0 or len(episodes) == 0:
            continue
        chosen = episodes[rng.integers(len(episodes), size=m)]
        frames = np.floor(rng.random(m) * source.lengths(chosen)).astype(np.int64)
        picks.append((k, np.stack([chosen, frames], 1)))
    return picks


def read_windows(
    mixture: Mixture, picks: list[tuple[int, np.ndarray]], image_size: int, rng: np.random.Generator | None = None
) -> dict:
    """The batch for ``picks`` (the policy.losses layout); images brought to ``image_size`` and, with ``rng``,
    augmented."""
    parts = []
    for k, pairs in picks:
        source = mixture.sources[k]
        items = [source.windows.window(int(e), int(t)) for e, t in pairs]
        images = torch.from_numpy(source.image_rows(source.rows(pairs[:, 0], pairs[:, 1])))
        parts.append(
            {
                "image": prepare(images, image_size, rng),
                "domain": torch.from_numpy(source.domain_ids[pairs[:, 0]]),
                **{key: torch.from_numpy(np.stack([item[key] for item in items])) for key in LOWDIM},
                "instruction": [item["instruction"] for item in items],
            }
        )
    out = {key: torch.cat([p[key] for p in parts]) for key in parts[0] if key != "instruction"}
    out["instruction"] = [text for p in parts for text in p["instruction"]]
    return out


def prepare(images: torch.Tensor, size: int, rng: np.random.Generator | None) -> torch.Tensor:
    """(B, H, W, 3) uint8 to (B, size, size, 3) uint8: with ``rng``, a random shift (replicate-padded crop, up to
    SHIFT_FRACTION of the side); a bilinear antialiased resize when H, W differ from ``size``; with ``rng``, a
    colour jitter (brightness, contrast, saturation, applied as one 3 x 3 colour transform per image)."""
    b, h, w, _ = images.shape
    if rng is not None:
        pad = max(1, round(h * SHIFT_FRACTION))
        dy, dx = (torch.from_numpy(v) for v in rng.integers(-pad, pad + 1, size=(2, b, 1)))
        rows = (torch.arange(h) + dy).clamp(0, h - 1)
        cols = (torch.arange(w) + dx).clamp(0, w - 1)
        images = images[torch.arange(b)[:, None, None], rows[:, :, None], cols[:, None, :]]
    resized = (h, w) != (size, size)
    if not resized and rng is None:
        return images
    x = images.float()
    if resized:
        x = F.interpolate(x.permute(0, 3, 1, 2), size=(size, size), mode="bilinear", antialias=True)
        x = x.permute(0, 2, 3, 1)
    if rng is not None:
        x = _jitter(x.reshape(b, -1, 3), rng).reshape(b, size, size, 3)
    return x.round_().clamp_(0, 255).to(torch.uint8)


def _jitter(x: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    """Brightness b, contrast c, saturation s on (B, N, 3) pixels, composed: x -> c b S x + (1 - c) b mu, with
    S = s I + (1 - s) 1 w^T (w = luma weights) and mu the image's mean value."""
    bright, contrast, sat = (torch.from_numpy(v) for v in rng.uniform(1 - JITTER, 1 + JITTER, (3, len(x), 1, 1)))
    luma = torch.tensor([[0.299, 0.587, 0.114]])
    saturate = sat.float() * torch.eye(3) + (1 - sat.float()) * luma.expand(3, 3)  # (B, 3, 3)
    scale = (contrast * bright).float()
    offset = ((1 - contrast) * bright).float() * x.mean(dim=(1, 2), keepdim=True)
    return torch.baddbmm(offset, x, saturate.transpose(1, 2) * scale)


class StepBatches(Dataset):
    """Item k = training batch k of this rank (``batch`` windows), augmented when ``augment``."""

    def __init__(self, mixture: Mixture, *, batch: int, image_size: int, seed: int, rank: int, augment: bool):
        self.mixture, self.batch, self.image_size = mixture, batch, image_size
        self.seed, self.rank, self.augment = seed, rank, augment

    def __getitem__(self, step: int) -> dict:
        rng = np.random.default_rng([self.seed, self.rank, step])
        return read_windows(
            self.mixture, draw(self.mixture, self.batch, rng), self.image_size, rng if self.augment else None
        )


def loader(batches: StepBatches, start: int, stop: int, workers: int, pin_memory: bool = False) -> DataLoader:
    """Batches ``start .. stop - 1`` in order, read ahead by ``workers`` processes (0 = in this process)."""
    return DataLoader(
        batches,
        batch_size=None,
        sampler=range(start, stop),
        num_workers=workers,
        prefetch_factor=4 if workers else None,
        persistent_workers=workers > 0,
        pin_memory=pin_memory,
        worker_init_fn=_init_worker,
    )


def _init_worker(_: int) -> None:
    """Workers leave SIGINT / SIGTERM (a Ctrl-C reaches the whole process group) to the training process, which
    finishes its step, saves a checkpoint and stops them; and each takes one torch thread, its share beside the
    training process (torch's worker loop sets 1 as well today: this states the project's rule, not its luck)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    torch.set_num_threads(1)
