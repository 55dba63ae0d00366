"""The objectives and their samplers, on normalised chunks.

``ddpm``: x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) eps with the cosine schedule (Nichol & Dhariwal; diffusers'
``squaredcos_cap_v2``), t uniform in {0 .. T-1}, the model predicts x0 (diffusers' "sample") or eps
("epsilon"); sampled by DDIM (eta 0, "leading" spacing: T = 100, 10 steps -> t = 90, 80, ..., 0, then abar = 1),
step for step as diffusers' DDIMScheduler (tested against it).
``flow`` (pi0 / openpi convention): x_t = t eps + (1 - t) x0, t ~ Beta(1.5, 1) * 0.999 + 0.001, the model
predicts the velocity eps - x0; sampled by Euler steps from t = 1 (noise) to t = 0 (data).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch

Predict = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]  # (x, t of shape (B,)) -> eps or velocity


def cosine_alphas_cumprod(steps: int, s: float = 0.008, max_beta: float = 0.999) -> torch.Tensor:
    """abar_t for t = 0 .. steps-1 of the cosine schedule, betas capped at ``max_beta``."""

    def f(t: float) -> float:
        return math.cos((t / steps + s) / (1 + s) * math.pi / 2) ** 2

    betas = torch.tensor([min(1 - f(i + 1) / f(i), max_beta) for i in range(steps)], dtype=torch.float64)
    return torch.cumprod(1 - betas, 0).float()


def ddpm_noising(
    x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor, alphas_cumprod: torch.Tensor, *, prediction: str
) -> tuple[torch.Tensor, torch.Tensor]:
    """(x_t, target: x0 or eps, as ``prediction``) for integer steps t (B,)."""
    a = alphas_cumprod[t].view(-1, *(1,) * (x0.ndim - 1))
    return a.sqrt() * x0 + (1 - a).sqrt() * noise, x0 if prediction == "x0" else noise


def flow_noising(x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(x_t, target velocity) for times t (B,) in (0, 1]."""
    t = t.view(-1, *(1,) * (x0.ndim - 1))
    return t * noise + (1 - t) * x0, noise - x0


def flow_times(n: int, device: torch.device, generator: torch.Generator | None = None) -> torch.Tensor:
    """openpi's training times Beta(1.5, 1) * 0.999 + 0.001 (Beta(a, 1) = U ** (1 / a))."""
    return torch.rand(n, device=device, generator=generator) ** (1 / 1.5) * 0.999 + 0.001


def ddim_timesteps(train_steps: int, steps: int) -> list[int]:
    ratio = train_steps // steps
    return [i * ratio for i in reversed(range(steps))]


def ddim_sample(
    predict: Predict,
    x: torch.Tensor,
    alphas_cumprod: torch.Tensor,
    steps: int,
    clip: float = 0.0,
    *,
    prediction: str,
) -> torch.Tensor:
    """Deterministic DDIM from the noise x to x0, the model predicting x0 or eps (``prediction``); the x0
    estimate is clipped to +-clip when clip > 0 (diffusers' clip_sample, which leaves the eps estimate as is)."""
    timesteps = ddim_timesteps(len(alphas_cumprod), steps)
    for i, t in enumerate(timesteps):
        a = alphas_cumprod[t]
        a_prev = alphas_cumprod[timesteps[i + 1]] if i + 1 < len(timesteps) else a.new_tensor(1.0)
        out = predict(x, torch.full((len(x),), t, device=x.device, dtype=torch.long))
        if prediction == "x0":
            x0, eps = out, (x - a.sqrt() * out) / (1 - a).sqrt()
        else:
            x0, eps = (x - (1 - a).sqrt() * out) / a.sqrt(), out
        if clip > 0:
            x0 = x0.clamp(-clip, clip)
        x = a_prev.sqrt() * x0 + (1 - a_prev).sqrt() * eps
    return x


def euler_sample(predict: Predict, x: torch.Tensor, steps: int) -> torch.Tensor:
    """Euler integration of the velocity from t = 1 to t = 0 in ``steps`` equal steps."""
    dt = 1.0 / steps
    for i in range(steps):
        t = torch.full((len(x),), 1.0 - i * dt, device=x.device)
        x = x - dt * predict(x, t)
    return x
