"""Typed training configuration: the optimisation settings (TrainConfig), the store mixture (MixtureEntry) and the
``--set SECTION.KEY=VALUE`` overrides."""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, fields

from advdex_common.errors import InputError

STAGES = ("pretrain", "posttrain")
PRECISIONS = ("auto", "fp32", "bf16")  # advdex_policy.device.autocast_dtype reads them


@dataclass
class TrainConfig:
    """Every optimisation setting of a run; saved in the checkpoint's config.json under ``train``."""

    steps: int = 20_000
    batch: int = 64  # global batch: split evenly over the ranks of a distributed run
    lr: float = 1e-3  # action expert, discriminator and state encoder (docs/policy.md, "What made it learn")
    backbone_lr_scale: float = 1.0  # backbone learning rate = lr * backbone_lr_scale (the tiny ViT starts random)
    warmup: int = 500  # linear warm-up steps, then cosine decay to 0 at ``steps``
    weight_decay: float = 0.01
    grad_clip: float = 1.0  # max global gradient norm
    ema_decay: float = 0.999  # EMA decay, ramped as min(ema_decay, (1 + k) / (10 + k))
    adv_weight: float = 0.1  # lambda = DANN schedule(progress) * adv_weight; 0 = discriminator only monitors
    save_every: int = 1000
    eval_every: int = 1000  # invariance probe and held-out losses
    log_every: int = 10
    seed: int = 0
    device: str = "auto"  # auto | cpu | cuda | cuda:N
    augment: bool = True  # random shift + colour jitter of training images
    workers: int = 2  # data-loader processes (0 = load in the training process)
    # hold the mixture's decoded images in memory when they take at most this many GB (0 = always read the stores)
    image_memory_gb: float = 4.0
    # auto: bf16 autocast where the device computes bf16 natively (CUDA, CPUs with AVX-512 BF16 or AMX), else fp32
    precision: str = "auto"
    compile: bool = False  # torch.compile the model's parts (docs/advdex-train.md, "Speed")
    threads: int | None = None  # torch threads of each training process; None: its share (distributed.threads)
    stage: str = "pretrain"
    val_fraction: float = 0.1  # held-out episodes per store (probe and validation loss)
    probe_windows: int = 512  # windows per split for the linear probe
    deterministic: bool = False  # torch.use_deterministic_algorithms(True)

    def __post_init__(self) -> None:
        positive = ("steps", "batch", "save_every", "eval_every", "log_every", "probe_windows")
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise InputError(f"train.{name} must be a positive integer, got {value!r}")
        for name in ("warmup", "workers"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise InputError(f"train.{name} must be a non-negative integer, got {value!r}")
        if self.threads is not None and (
            not isinstance(self.threads, int) or isinstance(self.threads, bool) or self.threads < 1
        ):
            raise InputError(f"--threads must be a positive integer, got {self.threads!r}")
        for name in ("lr", "backbone_lr_scale", "weight_decay", "grad_clip", "adv_weight", "image_memory_gb"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value) or value < 0:
                raise InputError(f"train.{name} must be a finite number >= 0, got {value!r}")
        if not 0 <= self.ema_decay < 1:
            raise InputError(f"train.ema_decay must be in [0, 1), got {self.ema_decay!r}")
        if not 0 <= self.val_fraction < 1:
            raise InputError(f"train.val_fraction must be in [0, 1), got {self.val_fraction!r}")
        if self.precision not in PRECISIONS:
            raise InputError(f"train.precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if self.stage not in STAGES:
            raise InputError(f"--stage must be one of {', '.join(STAGES)}, got {self.stage!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise InputError(f"unknown train setting {unknown[0]!r}; expected one of {', '.join(sorted(known))}")
        return cls(**values)


@dataclass(frozen=True)
class MixtureEntry:
    """One store of the mixture and its sampling weight (stores are drawn with probability weight / sum)."""

    url: str
    weight: float = 1.0

    @classmethod
    def parse(cls, text: str) -> MixtureEntry:
        """``STORE:WEIGHT`` (the last colon separates the weight, so URLs with ``://`` work)."""
        url, sep, weight = text.rpartition(":")
        try:
            value = float(weight) if sep else math.nan
        except ValueError:
            value = math.nan
        if not url or not math.isfinite(value) or value <= 0:
            raise InputError(
                f"--mix {text!r}: the weight must be a positive number; expected STORE:WEIGHT, e.g. a.zarr:5"
            )
        return cls(url, value)

    def resolved(self) -> str:
        """The URL with a local path made absolute (what config.json records, so --resume works from anywhere)."""
        return self.url if "://" in self.url else os.path.abspath(self.url)


def parse_sets(items: list[str]) -> dict[str, dict]:
    """``--set policy.KEY=VALUE`` / ``--set train.KEY=VALUE`` into {"policy": {...}, "train": {...}}; values are
    read as JSON when they parse (numbers, true/false, lists), otherwise as strings."""
    out: dict[str, dict] = {"policy": {}, "train": {}}
    for item in items:
        key, sep, raw = item.partition("=")
        section, dot, name = key.partition(".")
        if not sep or not dot or section not in out or not name:
            raise InputError(f"--set {item!r}: expected policy.KEY=VALUE or train.KEY=VALUE")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        out[section][name] = value
    return out
