"""AdvDexPolicy: backbone E_theta -> z_t; action expert P_phi denoising a JAAS chunk given z_t and s_t; domain
discriminator D_psi on [z_t, s_t] behind the gradient reversal layer; the normaliser from the stores' stats."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_DIM
from advdex_policy.adversary import DomainDiscriminator, grl
from advdex_policy.backbone import build_backbone
from advdex_policy.config import PolicyConfig
from advdex_policy.diffusion import (
    cosine_alphas_cumprod,
    ddim_sample,
    ddpm_noising,
    euler_sample,
    flow_noising,
    flow_times,
)
from advdex_policy.dit import ActionExpert
from advdex_policy.normalizer import Normalizer


def masked_mse(pred: torch.Tensor, target: torch.Tensor, active: torch.Tensor) -> torch.Tensor:
    """Mean squared error over the active elements only, normalised by their count."""
    return torch.where(active, (pred - target) ** 2, 0).sum() / active.sum().clamp_min(1)


class AdvDexPolicy(nn.Module):
    """The whole policy. ``stats``: a store's masked stats (required: the model never runs unnormalised);
    ``domains``: the domain label names, in label order. ``pretrained=False`` skips loading an hf backbone's
    weights (a checkpoint's follow)."""

    def __init__(self, config: PolicyConfig, stats: dict, domains: list[str], *, pretrained: bool = True):
        super().__init__()
        config.validate()
        if len(domains) != config.n_domains or len(set(domains)) != len(domains):
            raise InputError(f"domains must be {config.n_domains} distinct names (n_domains), got {list(domains)}")
        self.config, self.domains = config, list(domains)
        self.normalizer = Normalizer(stats, relative=config.action_frame == "relative")
        self.backbone = build_backbone(config, pretrained)
        self.cognition_dim = self.backbone.out_dim
        self.head = ActionExpert(config, self.cognition_dim)
        self.discriminator = DomainDiscriminator(self.cognition_dim + 2 * JAAS_DIM, config.disc_hidden, len(domains))
        self.register_buffer("alphas_cumprod", cosine_alphas_cumprod(config.train_timesteps), persistent=False)

    def backbone_parameters(self) -> list[nn.Parameter]:
        return list(self.backbone.parameters())

    def head_parameters(self) -> list[nn.Parameter]:
        """The action expert's and the discriminator's parameters."""
        return [*self.head.parameters(), *self.discriminator.parameters()]

    def compile_parts(self) -> None:
        """torch.compile, in place, every part a training step runs except the frozen sentence encoder (the
        parameter names stay, so checkpoints are unchanged). Compiling takes about a minute on a CPU core."""
        if self.config.hf_dir:
            raise InputError("compiling is supported for the tiny and cnn backbones, not an hf backbone")
        for part in (*self.backbone.traceable_parts(), self.head, self.discriminator):
            part.compile()

    def encode(self, images: torch.Tensor, instructions: list[str]) -> torch.Tensor:
        """z_t (B, cognition_dim) of uint8 images (B, H, W, 3) and their instructions."""
        if len(instructions) != len(images):
            raise InputError(f"{len(images)} images but {len(instructions)} instructions")
        return self.backbone(images, list(instructions))

    def state_input(self, state: torch.Tensor, state_mask: torch.Tensor) -> torch.Tensor:
        """(B, 216) = concat(normalised state where observed else 0, mask)."""
        mask = state_mask.bool() & self.normalizer.observed
        return torch.cat([torch.where(mask, self.normalizer.normalize(state), 0), mask.float()], dim=-1)

    def expert_state(
        self,
        state: torch.Tensor,
        state_mask: torch.Tensor,
        history: torch.Tensor | None = None,
        history_mask: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The action expert's state input (B, 216 K): ``state_input`` of the current state, then of the K - 1
        states before it (``history`` (B, K - 1, 108), oldest first), K = ``config.state_history``."""
        current = self.state_input(state, state_mask)
        k = self.config.state_history
        if k == 1:
            return current
        if history is None or history_mask is None or tuple(history.shape[1:]) != (k - 1, JAAS_DIM):
            got = None if history is None else tuple(history.shape)
            raise InputError(f"this policy sees {k} states: history must be (B, {k - 1}, {JAAS_DIM}), got {got}")
        past = self.state_input(history, history_mask)  # (B, K - 1, 216)
        return torch.cat([current, past.flatten(1)], dim=-1)

    def losses(self, batch: dict, adv_lambda: float = 0.0, domain_weights: torch.Tensor | None = None) -> dict:
        """The training losses of a batch of windows (see the package docstring for the keys).

        ``loss`` = L_MSE + L_D. The paper's L_MSE + lambda * L_D game is played by the gradient reversal
        layer: D_psi always descends L_D at full weight, while the backbone receives -lambda times its gradient
        (adv_lambda = 0: none at all, z_t is detached and D_psi is a pure monitor)."""
        cfg = self.config
        z = self.encode(batch["image"], batch["instruction"])
        state = self.state_input(batch["state"], batch["state_mask"])
        active = batch["action_mask"].bool() & ~batch["is_pad"].bool()[..., None] & self.normalizer.observed
        if self.normalizer.relative:  # an offset needs the state of its slot
            active &= batch["state_mask"].bool()[:, None]
        x0 = torch.where(active, self.normalizer.encode_chunk(batch["action"], batch["state"]), 0)
        noise = torch.randn_like(x0)
        if cfg.objective == "ddpm":
            t = torch.randint(0, cfg.train_timesteps, (len(x0),), device=x0.device)
            x_t, target = ddpm_noising(x0, noise, t, self.alphas_cumprod, prediction=cfg.prediction)
        else:
            t = flow_times(len(x0), x0.device)
            x_t, target = flow_noising(x0, noise, t)
        drop = torch.rand(len(x0), device=x0.device) < cfg.cfg_dropout if cfg.cfg_dropout > 0 else None
        expert_state = self.expert_state(
            batch["state"], batch["state_mask"], batch.get("history"), batch.get("history_mask")
        )
        pred = self.head(x_t, active, t, self.head.condition(z, expert_state, drop))
        loss_mse = masked_mse(pred, target, active)
        features = grl(z, adv_lambda) if adv_lambda > 0 else z.detach()
        logits = self.discriminator(torch.cat([features, state], dim=-1))
        domain = batch["domain"]
        loss_d = F.cross_entropy(logits, domain, weight=domain_weights)
        with torch.no_grad():
            hit = (logits.argmax(-1) == domain).float()
            recall = [hit[domain == k].mean() for k in range(len(self.domains)) if (domain == k).any()]
        return {
            "loss": loss_mse + loss_d,
            "loss_mse": loss_mse.detach(),
            "loss_d": loss_d.detach(),
            "disc_acc": hit.mean(),
            "disc_balanced_acc": torch.stack(recall).mean(),
            "z": z.detach(),
        }

    @torch.inference_mode()
    def sample(
        self,
        images: torch.Tensor,
        instructions: list[str],
        state: torch.Tensor,
        state_mask: torch.Tensor,
        generator: torch.Generator | None = None,
        action_mask: torch.Tensor | None = None,
        steps: int | None = None,
        noise: torch.Tensor | None = None,
        history: torch.Tensor | None = None,
        history_mask: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """A denormalised JAAS chunk (B, H, 108) per observation, 0 outside its mask. The noisy action tokens'
        mask is ``action_mask`` (B, 108), by default the state's mask, within the slots the stats saw.
        ``noise`` (B, H, 108): the sampler's starting noise, instead of drawing it from ``generator``.
        ``history`` / ``history_mask`` (B, K - 1, 108): the states before ``state`` (``expert_state``)."""
        mask = self.action_mask(state_mask if action_mask is None else action_mask, state_mask)
        z = self.encode(images, instructions)
        x = self.denoise(z, self.expert_state(state, state_mask, history, history_mask), mask, generator, steps, noise)
        return torch.where(mask[:, None], self.normalizer.decode_chunk(x, state), 0)

    def action_mask(self, mask: torch.Tensor, state_mask: torch.Tensor | None = None) -> torch.Tensor:
        """The slots a chunk is predicted for: ``mask`` within the slots the stats saw (and, for relative chunks,
        within the state's mask ``state_mask``: an offset needs its state)."""
        mask = mask.bool() & self.normalizer.observed
        return mask & state_mask.bool() if self.normalizer.relative and state_mask is not None else mask

    @torch.inference_mode()
    def denoise(
        self,
        z: torch.Tensor,
        state: torch.Tensor,
        mask: torch.Tensor,
        generator: torch.Generator | None = None,
        steps: int | None = None,
        noise: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The sampler alone, from z_t, ``expert_state(...)`` and the (B, 108) action mask: noise (``noise``, or
        drawn from ``generator``) -> DDIM or Euler steps (with classifier-free guidance when cfg_scale != 1) ->
        the normalised chunk (``normalizer.decode_chunk`` makes it JAAS)."""
        cfg, steps = self.config, steps or self.config.sample_steps
        if cfg.objective == "ddpm" and not 1 <= steps <= cfg.train_timesteps:
            raise InputError(f"DDIM steps must be in 1..{cfg.train_timesteps} (train_timesteps), got {steps}")
        mask = mask[:, None].expand(-1, cfg.horizon, -1)
        if noise is None:
            x = torch.randn(mask.shape, generator=generator, device=mask.device)
        elif tuple(noise.shape) != tuple(mask.shape):
            raise InputError(f"noise must have shape {tuple(mask.shape)}, got {tuple(noise.shape)}")
        else:
            x = noise.to(device=mask.device, dtype=torch.float32)
        guided = cfg.cfg_scale != 1
        if guided:  # one batch of [conditional, unconditional]
            drop = torch.arange(2 * len(z), device=z.device) >= len(z)
            cond = self.head.condition(torch.cat([z, z]), torch.cat([state, state]), drop)
            mask2 = torch.cat([mask, mask])
        else:
            cond = self.head.condition(z, state)

        def predict(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            if not guided:
                return self.head(x, mask, t, cond)
            out_c, out_u = self.head(torch.cat([x, x]), mask2, torch.cat([t, t]), cond).chunk(2)
            return out_u + cfg.cfg_scale * (out_c - out_u)

        if cfg.objective == "ddpm":
            x = ddim_sample(predict, x, self.alphas_cumprod, steps, cfg.sample_clip, prediction=cfg.prediction)
        else:
            x = euler_sample(predict, x, steps)
        return x
