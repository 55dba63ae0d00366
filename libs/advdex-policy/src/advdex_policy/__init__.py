"""The AdvDex policy: backbone E_theta -> cognition token z_t, DiT action expert P_phi over a JAAS chunk,
domain discriminator D_psi behind a gradient reversal layer (docs/policy.md has the architecture and numbers).

API summary::

    config = PolicyConfig(backbone="tiny" | "hf:<dir>", horizon=16, action_head="dit" | "causal",
                          objective="ddpm" | "flow", sample_steps=10, cfg_dropout=0.0, cfg_scale=1.0, n_domains=2)
    config.to_dict() / PolicyConfig.from_dict(d)          # config.json's "policy" section
    model = AdvDexPolicy(config, stats, domains)          # stats: a store's masked stats (required); domains: names
    z = model.encode(images (B,H,W,3) uint8, instructions)  # (B, model.cognition_dim)
    out = model.losses(batch, adv_lambda, domain_weights) # batch: image, instruction, state, state_mask, action,
        # action_mask, is_pad, domain (a collated WindowDataset batch with domain as label ids)
        # -> loss (backward this), loss_mse, loss_d, disc_acc, disc_balanced_acc, z (detached)
    chunk = model.sample(images, instructions, state, state_mask, generator=None)  # (B, H, 108), denormalised
    model.denoise(z, model.expert_state(state, state_mask), mask)  # the sampler alone (for benchmarks)
    model.backbone_parameters(), model.head_parameters()  # head = action expert + discriminator
    grl(x, lam); dann_lambda(progress, max_weight); inverse_frequency_weights(counts) -> CE weights
    combine_stats([store.stats, ...])                     # the stats of several stores together
    save_checkpoint(dir, model, ema_state=..., extra_config=..., metrics_path=..., training_state=callback)
    load_checkpoint(dir, use_ema=True, map_location="cpu") -> AdvDexPolicy   # verifies MANIFEST.json
    policy = CheckpointPolicy(dir or model, seed=0); policy.reset(task, instruction)
    chunk (H, 108) float32, mask (108,) bool = policy.act({"image", "state", "state_mask", "instruction"})
    count_flops(config, batch) -> forward FLOPs of one training step's model pass (x3 for forward + backward)

``loss`` is L_MSE + L_D: the gradient reversal layer gives the backbone -adv_lambda times L_D's gradient
(the paper's L_MSE + lambda L_D game) while D_psi always learns at full weight; adv_lambda = 0 detaches z_t,
so D_psi is a monitor and "w/o Adv" runs report the same diagnostics.
"""

from advdex_policy.adversary import DomainDiscriminator, dann_lambda, grl, inverse_frequency_weights
from advdex_policy.checkpoint import load_checkpoint, save_checkpoint
from advdex_policy.config import PolicyConfig
from advdex_policy.flops import count_flops
from advdex_policy.interface import CheckpointPolicy, Policy
from advdex_policy.model import AdvDexPolicy
from advdex_policy.normalizer import Normalizer, combine_stats

__all__ = [
    "AdvDexPolicy",
    "CheckpointPolicy",
    "DomainDiscriminator",
    "Normalizer",
    "Policy",
    "PolicyConfig",
    "combine_stats",
    "count_flops",
    "dann_lambda",
    "grl",
    "inverse_frequency_weights",
    "load_checkpoint",
    "save_checkpoint",
]
