"""The action expert P_phi: a DiT over the H action tokens of a normalised JAAS chunk (as DiT's models.py).

Each noisy action token is ``concat(x * mask, mask)`` (VITRA), the state is ``concat(s * mask, mask)``.
``dit``: bidirectional attention over the H action tokens; AdaLN-Zero on c = t-embedding + z-embedding +
state embedding. ``causal`` (vitra-style): causal attention over [cognition, state, H action tokens]; AdaLN-Zero
on c = t-embedding + z-embedding. The output is the noise (ddpm) or the velocity (flow) of every action slot.
"""

from __future__ import annotations

import torch
from torch import nn

from advdex_common.jaas import JAAS_DIM
from advdex_policy.config import PolicyConfig
from advdex_policy.layers import Attention, mlp, sinusoid, xavier_init

FREQ_DIM = 256  # DiT's sinusoid width for the timestep


def modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    return x * (1 + scale[:, None]) + shift[:, None]


class DiTBlock(nn.Module):
    """x + gate * f(LN(x) * (1 + scale) + shift) for attention and MLP; shift/scale/gate from c."""

    def __init__(self, dim: int, heads: int, mlp_ratio: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.attn = Attention(dim, heads)
        self.norm2 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.mlp = mlp(dim, mlp_ratio)
        self.adaLN_modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 6 * dim))

    def forward(self, x: torch.Tensor, c: torch.Tensor, causal: bool) -> torch.Tensor:
        shift_msa, scale_msa, gate_msa, shift_mlp, scale_mlp, gate_mlp = self.adaLN_modulation(c).chunk(6, dim=1)
        x = x + gate_msa[:, None] * self.attn(modulate(self.norm1(x), shift_msa, scale_msa), causal)
        return x + gate_mlp[:, None] * self.mlp(modulate(self.norm2(x), shift_mlp, scale_mlp))


class FinalLayer(nn.Module):
    def __init__(self, dim: int, out: int):
        super().__init__()
        self.norm_final = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.linear = nn.Linear(dim, out)
        self.adaLN_modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 2 * dim))

    def forward(self, x: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        shift, scale = self.adaLN_modulation(c).chunk(2, dim=1)
        return self.linear(modulate(self.norm_final(x), shift, scale))


class ActionExpert(nn.Module):
    """``forward(x, mask, t, condition(z, state))`` -> (B, H, 108): the noise or velocity of the noisy chunk x.

    ``x``, ``mask``: (B, H, 108) normalised noisy chunk and its active slots; ``t``: (B,) timestep (ddpm: an
    integer step, flow: a time in [0, 1]); ``state``: (B, 216 K) = concat(normalised state * mask, mask) of the
    current state and of the K - 1 before it (K = ``state_history``).
    """

    def __init__(self, config: PolicyConfig, cond_dim: int):
        super().__init__()
        d, self.horizon = config.dit_dim, config.horizon
        self.causal = config.action_head == "causal"
        self.time_scale = float(config.train_timesteps) if config.objective == "flow" else 1.0
        self.action_in = nn.Linear(2 * JAAS_DIM, d)
        state_dim = 2 * JAAS_DIM * config.state_history
        self.state_in = nn.Sequential(nn.Linear(state_dim, d), nn.SiLU(), nn.Linear(d, d))
        self.cond_in = nn.Linear(cond_dim, d)
        self.t_embedder = nn.Sequential(nn.Linear(FREQ_DIM, d), nn.SiLU(), nn.Linear(d, d))
        n_tokens = config.horizon + (2 if self.causal else 0)
        self.register_buffer("pos_embed", sinusoid(torch.arange(n_tokens), d)[None], persistent=False)
        self.blocks = nn.ModuleList(DiTBlock(d, config.dit_heads, config.mlp_ratio) for _ in range(config.dit_depth))
        self.final_layer = FinalLayer(d, JAAS_DIM)
        self.null_cond = nn.Parameter(torch.zeros(cond_dim)) if config.cfg_dropout > 0 else None
        self.initialize_weights()

    def initialize_weights(self) -> None:
        """DiT's: Xavier Linears, N(0, 0.02) timestep MLP, zero AdaLN modulations and output: each block starts
        as the identity and the first prediction is exactly 0."""
        xavier_init(self)
        nn.init.normal_(self.t_embedder[0].weight, std=0.02)
        nn.init.normal_(self.t_embedder[2].weight, std=0.02)
        for block in self.blocks:
            nn.init.zeros_(block.adaLN_modulation[-1].weight)
            nn.init.zeros_(block.adaLN_modulation[-1].bias)
        for layer in (self.final_layer.adaLN_modulation[-1], self.final_layer.linear):
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)

    def condition(
        self, z: torch.Tensor, state: torch.Tensor, drop: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """What stays fixed over the denoising steps: the AdaLN condition without its timestep part, and the
        causal head's [cognition, state] prefix tokens. ``drop`` (B,) bool replaces z by the null condition."""
        if drop is not None:
            z = torch.where(drop[:, None], self.null_cond.to(z.dtype), z)
        z, s = self.cond_in(z), self.state_in(state)
        if self.causal:
            return z, torch.stack([z, s], dim=1)
        return z + s, None

    def forward(
        self, x: torch.Tensor, mask: torch.Tensor, t: torch.Tensor, cond: tuple[torch.Tensor, torch.Tensor | None]
    ) -> torch.Tensor:
        c, prefix = cond
        tokens = self.action_in(torch.cat([torch.where(mask, x, 0), mask.to(x.dtype)], dim=-1))
        if prefix is not None:
            tokens = torch.cat([prefix, tokens], dim=1)
        tokens = tokens + self.pos_embed
        c = c + self.t_embedder(sinusoid(t * self.time_scale, FREQ_DIM))
        for block in self.blocks:
            tokens = block(tokens, c, self.causal)
        return self.final_layer(tokens[:, -self.horizon :], c)
