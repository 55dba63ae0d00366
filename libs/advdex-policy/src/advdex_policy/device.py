"""The ``--device`` option of the tools that run the policy: auto | cpu | cuda | cuda:N."""

from __future__ import annotations

import torch

from advdex_common.errors import InputError


def pick_device(name: str, local_rank: int = 0) -> torch.device:
    """``auto``: CUDA (this process's local GPU, ``local_rank``) when present, else CPU; ``cuda`` / ``cuda:N`` must
    be available; anything else is an InputError."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name.startswith("cuda"):
        if not torch.cuda.is_available():
            raise InputError(f"--device {name}: CUDA is not available on this machine; use --device cpu or auto")
        return torch.device(name if ":" in name else f"cuda:{local_rank}")
    if name != "cpu":
        raise InputError(f"--device must be auto, cpu, cuda or cuda:N, got {name!r}")
    return torch.device("cpu")
