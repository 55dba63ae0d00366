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


PRECISIONS = ("auto", "fp32", "bf16")


def native_bf16(device: torch.device) -> bool:
    """Whether ``device`` computes bf16 matmuls natively: a CUDA GPU that supports bf16, or a CPU with AVX-512 BF16
    or AMX (without them, oneDNN emulates bf16 and it is slower than fp32)."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line for line in f if line.startswith("flags")), "").split()
    except OSError:  # not Linux: no way to tell, so no bf16 by default
        return False
    return "avx512_bf16" in flags or "amx_bf16" in flags


def autocast_dtype(precision: str, device: torch.device) -> torch.dtype | None:
    """The autocast dtype of ``precision`` on ``device`` (None: fp32 throughout). ``auto`` is bf16 where the device
    has it natively, else fp32; ``bf16`` is bf16 wherever asked (emulated on a CPU without it)."""
    if precision not in PRECISIONS:
        raise InputError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    if precision == "bf16" or (precision == "auto" and native_bf16(device)):
        return torch.bfloat16
    return None
