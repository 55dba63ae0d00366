"""The gradient reversal layer, the DANN schedule, inverse-frequency weights and the monitor mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from tests.policy.policy_stats import synthetic_policy_stats

from advdex_policy import AdvDexPolicy, PolicyConfig, dann_lambda, grl, inverse_frequency_weights

DOMAINS = ["human_glove", "dexh13", "gripper"]


@pytest.fixture(scope="module")
def model() -> AdvDexPolicy:
    x = np.random.default_rng(0).normal(size=(20, 108)).astype(np.float32)
    mask = np.zeros((20, 108), bool)
    mask[:, :54] = True
    config = PolicyConfig(
        image_size=16,
        patch_size=8,
        vit_dim=32,
        vit_depth=1,
        vit_heads=2,
        horizon=4,
        dit_dim=32,
        dit_depth=1,
        dit_heads=2,
        disc_hidden=16,
        n_domains=3,
    )
    return AdvDexPolicy(config, synthetic_policy_stats(x, mask), DOMAINS)


@pytest.fixture
def batch() -> dict:
    g = torch.Generator().manual_seed(0)
    mask = torch.zeros(6, 108, dtype=torch.bool)
    mask[:, :54] = True
    return {
        "image": torch.randint(0, 256, (6, 16, 16, 3), generator=g, dtype=torch.uint8),
        "instruction": ["pick up the red ball", "open the drawer", "pour water"] * 2,
        "state": torch.randn(6, 108, generator=g),
        "state_mask": mask,
        "action": torch.randn(6, 4, 108, generator=g),
        "action_mask": mask[:, None].repeat(1, 4, 1),
        "is_pad": torch.zeros(6, 4, dtype=torch.bool),
        "domain": torch.tensor([0, 0, 0, 0, 1, 2]),
    }


def grads(model: AdvDexPolicy, loss: torch.Tensor) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """d loss / d (backbone parameters), d loss / d (discriminator parameters)."""
    model.zero_grad()
    loss.backward()
    backbone = [p.grad.clone() for p in model.backbone_parameters()]
    return backbone, [p.grad.clone() for p in model.discriminator.parameters()]


def test_grl_reverses_exactly(model, batch):
    lam = 0.25  # a power of two: -lambda * g is exact in floating point, so the gradients must be equal

    def domain_loss(through_grl: bool) -> torch.Tensor:
        z = model.encode(batch["image"], batch["instruction"])
        z = grl(z, lam) if through_grl else z
        state = model.state_input(batch["state"], batch["state_mask"])
        return F.cross_entropy(model.discriminator(torch.cat([z, state], -1)), batch["domain"])

    plain_backbone, plain_disc = grads(model, domain_loss(False))
    reversed_backbone, reversed_disc = grads(model, domain_loss(True))
    assert any(g.abs().sum() > 0 for g in plain_backbone)
    for g, r in zip(plain_backbone, reversed_backbone, strict=True):
        assert torch.equal(r, -lam * g)
    for g, r in zip(plain_disc, reversed_disc, strict=True):
        assert torch.equal(g, r)
    x = torch.randn(3, requires_grad=True)
    assert torch.equal(grl(x, lam), x)  # identity forward


def test_losses_give_the_backbone_minus_lambda_times_the_domain_gradient(model, batch):
    """backbone grad of loss(adv = lambda) - that of loss(adv = 0, monitor) = -lambda d L_D / d theta; the
    discriminator's gradient is the same in both."""
    lam = 0.5

    def run(adv: float):
        torch.manual_seed(0)
        out = model.losses(batch, adv_lambda=adv)
        return out, grads(model, out["loss"])

    monitor, (monitor_backbone, monitor_disc) = run(0.0)
    adversarial, (adv_backbone, adv_disc) = run(lam)
    assert monitor["loss"].item() == pytest.approx(adversarial["loss"].item())
    z = model.encode(batch["image"], batch["instruction"])
    state = model.state_input(batch["state"], batch["state_mask"])
    domain_backbone, _ = grads(model, F.cross_entropy(model.discriminator(torch.cat([z, state], -1)), batch["domain"]))
    for m, a, d in zip(monitor_backbone, adv_backbone, domain_backbone, strict=True):
        torch.testing.assert_close(a - m, -lam * d, rtol=1e-4, atol=1e-7)
    for m, a in zip(monitor_disc, adv_disc, strict=True):
        torch.testing.assert_close(a, m)
    assert any(g.abs().sum() > 0 for g in monitor_disc)  # "w/o Adv": the discriminator still trains
    assert set(monitor) == {"loss", "loss_mse", "loss_d", "disc_acc", "disc_balanced_acc", "z"}
    assert monitor["z"].shape == (6, model.cognition_dim) and not monitor["z"].requires_grad


def test_domain_weights_balance_the_cross_entropy(model, batch):
    weights = inverse_frequency_weights([4, 1, 1])
    torch.manual_seed(0)
    out = model.losses(batch, domain_weights=weights)
    z = out["z"]
    state = model.state_input(batch["state"], batch["state_mask"])
    ce = F.cross_entropy(model.discriminator(torch.cat([z, state], -1)), batch["domain"], reduction="none")
    per_domain = torch.stack([ce[batch["domain"] == k].mean() for k in range(3)])
    assert out["loss_d"].item() == pytest.approx(per_domain.mean().item(), rel=1e-5)


def test_inverse_frequency_weights():
    torch.testing.assert_close(inverse_frequency_weights([30, 10]), torch.tensor([2 / 3, 2.0]))
    torch.testing.assert_close(inverse_frequency_weights([5, 4, 1]) @ torch.tensor([5.0, 4, 1]), torch.tensor(10.0))
    torch.testing.assert_close(inverse_frequency_weights([3, 0, 3]), torch.tensor([1.0, 0.0, 1.0]))


def test_dann_lambda_schedule():
    assert dann_lambda(0.0, 1.0) == 0.0
    assert dann_lambda(1.0, 0.5) == pytest.approx(0.5 * (2 / (1 + math.exp(-10)) - 1))
    assert dann_lambda(0.1, 1.0) == pytest.approx(2 / (1 + math.exp(-1)) - 1)
    assert dann_lambda(-1.0, 1.0) == 0.0 and dann_lambda(2.0, 1.0) == dann_lambda(1.0, 1.0)
    values = [dann_lambda(p / 10, 1.0) for p in range(11)]
    assert values == sorted(values)
    assert dann_lambda(0.7, 0.0) == 0.0
