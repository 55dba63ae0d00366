"""Processes and machines through torch.distributed: under ``torchrun`` (WORLD_SIZE > 1) every process joins a
process group (gloo on CPU, NCCL on CUDA) and the model is wrapped in DistributedDataParallel."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist

from advdex_common.threads import core_share, omp_threads
from advdex_policy.device import pick_device


@dataclass(frozen=True)
class Dist:
    rank: int
    world: int
    device: torch.device

    @property
    def main(self) -> bool:
        return self.rank == 0

    @property
    def active(self) -> bool:
        return self.world > 1


def setup(device: str) -> Dist:
    """Join the process group torchrun describes in the environment; a single process otherwise."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank, local_rank = int(os.environ.get("RANK", "0")), int(os.environ.get("LOCAL_RANK", "0"))
    target = pick_device(device, local_rank)
    if world > 1 and not dist.is_initialized():
        if target.type == "cuda":
            torch.cuda.set_device(target)
        dist.init_process_group("nccl" if target.type == "cuda" else "gloo")
    return Dist(rank, world, target)


def threads(requested: int | None) -> int:
    """torch's intra-op threads for this training process: ``requested`` (--threads), else OMP_NUM_THREADS when
    the user set it, else the usable cores shared among the training processes of this machine (torchrun's
    LOCAL_WORLD_SIZE, else 1). torchrun puts OMP_NUM_THREADS=1 into every process when it starts several and
    finds none set; that 1 would leave all but one core per process idle, so there it counts as unset."""
    if requested is not None:
        return requested
    local = int(os.environ.get("LOCAL_WORLD_SIZE", "1"))
    omp = omp_threads()
    if omp is not None and not (local > 1 and omp == 1):
        return omp
    return core_share(local)


def teardown(info: Dist) -> None:
    if info.active and dist.is_initialized():
        dist.destroy_process_group()


def all_max(info: Dist, values: list[float]) -> list[float]:
    """Elementwise maximum over ranks (flags: any rank asks to stop, any rank saw a NaN)."""
    if not info.active:
        return values
    t = torch.tensor(values, dtype=torch.float64, device=info.device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return t.tolist()


def all_mean(info: Dist, values: list[float]) -> list[float]:
    """Elementwise mean over ranks (the logged losses of a distributed step)."""
    if not info.active:
        return values
    t = torch.tensor(values, dtype=torch.float64, device=info.device)
    dist.all_reduce(t)
    return (t / info.world).tolist()
