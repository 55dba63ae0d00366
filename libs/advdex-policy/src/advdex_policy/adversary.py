"""Domain-adversarial parts (Ganin & Lempitsky): the gradient reversal layer, the DANN lambda schedule, the
domain discriminator D_psi on [z_t, s_t] and inverse-frequency class weights."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from advdex_policy.layers import xavier_init


class _GradientReversal(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x: torch.Tensor, lam: float) -> torch.Tensor:
        ctx.lam = lam
        return x.view_as(x)

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> tuple[torch.Tensor, None]:
        return -ctx.lam * grad, None


def grl(x: torch.Tensor, lam: float) -> torch.Tensor:
    """Identity forward; the gradient times -lam backward."""
    return _GradientReversal.apply(x, float(lam))


def dann_lambda(progress: float, max_weight: float) -> float:
    """max_weight * (2 / (1 + exp(-10 p)) - 1), p = training progress clamped to [0, 1]."""
    p = min(max(float(progress), 0.0), 1.0)
    return max_weight * (2 / (1 + math.exp(-10 * p)) - 1)


def inverse_frequency_weights(counts: Sequence[float]) -> torch.Tensor:
    """Cross-entropy class weights n / (K * n_k) from per-domain sample counts (or mixture probabilities):
    1 for balanced domains; every domain then weighs the same in the loss. Absent domains (n_k = 0) get 0."""
    counts = torch.as_tensor(counts, dtype=torch.float32)
    present = counts > 0
    weights = torch.zeros_like(counts)
    weights[present] = counts.sum() / (present.sum() * counts[present])
    return weights


class DomainDiscriminator(nn.Module):
    """D_psi: an MLP from [z_t, state input] to one logit per domain."""

    def __init__(self, in_dim: int, hidden: int, n_domains: int):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, n_domains)
        )
        xavier_init(self)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)
