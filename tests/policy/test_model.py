"""AdvDexPolicy: DiT zero-init, masked / padded slots, causal attention, sampling, guidance, normalisation,
the sentence encoder and count_flops."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tests.policy.policy_stats import synthetic_policy_stats
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from advdex_common.errors import InputError
from advdex_common.store import masked_stats
from advdex_policy import AdvDexPolicy, Normalizer, PolicyConfig, combine_stats, count_flops, text
from advdex_policy.normalizer import STD_FLOOR
from advdex_policy.text import SentenceEncoder

DOMAINS = ["human_glove", "dexh13"]
HEADS = [("dit", "ddpm"), ("causal", "ddpm"), ("dit", "flow")]


def make_stats(seed: int = 0) -> dict:
    """Right hand always observed, left wrist half the time, left fingers never."""
    rng = np.random.default_rng(seed)
    x = (rng.normal(size=(40, 108)) * 0.3 + 0.1).astype(np.float32)
    mask = np.zeros((40, 108), bool)
    mask[:, :54] = True
    mask[::2, 54:63] = True
    return synthetic_policy_stats(x, mask)


def tiny(**overrides) -> PolicyConfig:
    sizes = dict(image_size=16, patch_size=8, vit_dim=32, vit_depth=1, vit_heads=2, fuse_depth=1, horizon=4)
    sizes.update(dit_dim=32, dit_depth=2, dit_heads=2, disc_hidden=16)
    return PolicyConfig(**{**sizes, **overrides})


def make_batch(b: int = 4, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    mask = torch.zeros(b, 108, dtype=torch.bool)
    mask[:, :54] = True
    is_pad = torch.zeros(b, 4, dtype=torch.bool)
    is_pad[0, -2:] = True
    return {
        "image": torch.randint(0, 256, (b, 16, 16, 3), generator=g, dtype=torch.uint8),
        "instruction": ["pick up the red ball", "open the drawer"] * (b // 2),
        "state": torch.randn(b, 108, generator=g),
        "state_mask": mask,
        "action": torch.randn(b, 4, 108, generator=g),
        "action_mask": mask[:, None].repeat(1, 4, 1),
        "is_pad": is_pad,
        "domain": torch.arange(b) % 2,
    }


def randomised(model: AdvDexPolicy) -> AdvDexPolicy:
    """Non-zero head weights, so that every input reaches the prediction (zero-init would hide it)."""
    torch.manual_seed(1)
    for p in model.head.parameters():
        nn.init.normal_(p, std=0.2)
    return model


@pytest.mark.parametrize("head", ["dit", "causal"])
def test_dit_zero_init_blocks_are_identity_and_prediction_is_zero(head):
    model = AdvDexPolicy(tiny(action_head=head), make_stats(), DOMAINS)
    batch = make_batch()
    z = model.encode(batch["image"], batch["instruction"])
    cond = model.head.condition(z, model.state_input(batch["state"], batch["state_mask"]))
    out = model.head(torch.randn(4, 4, 108), batch["action_mask"], torch.tensor([0, 5, 50, 99]), cond)
    assert out.shape == (4, 4, 108) and torch.equal(out, torch.zeros_like(out))
    tokens, c = torch.randn(4, 6, 32), torch.randn(4, 32)
    for block in model.head.blocks:
        assert torch.equal(block(tokens, c, head == "causal"), tokens)


@pytest.mark.parametrize(("head", "objective"), HEADS)
def test_masked_slots_and_padded_steps_do_not_change_the_loss(head, objective):
    model = randomised(AdvDexPolicy(tiny(action_head=head, objective=objective), make_stats(), DOMAINS))
    batch = make_batch()

    def losses(b):
        torch.manual_seed(0)
        out = model.losses(b, adv_lambda=0.3)
        return out["loss_mse"], out["loss_d"]

    reference = losses(batch)
    perturbed = {k: v.clone() if torch.is_tensor(v) else v for k, v in batch.items()}
    perturbed["action"][~batch["action_mask"]] = float("nan")
    perturbed["action"][batch["is_pad"]] = 1e6
    perturbed["state"][~batch["state_mask"]] = float("inf")
    assert losses(perturbed) == reference
    perturbed["action"][1, 0, 3] += 1.0  # an active slot does count
    assert losses(perturbed)[0] != reference[0]


def test_loss_is_the_mean_over_active_slots():
    from advdex_policy.model import masked_mse

    pred, target = torch.randn(2, 3, 5), torch.randn(2, 3, 5)
    active = torch.rand(2, 3, 5) > 0.5
    assert masked_mse(pred, target, active).item() == pytest.approx(((pred - target)[active] ** 2).mean().item())


def test_causal_head_sees_only_the_prefix_and_earlier_actions():
    model = randomised(AdvDexPolicy(tiny(action_head="causal"), make_stats(), DOMAINS))
    cond = model.head.condition(torch.randn(2, 32), torch.randn(2, 216))
    mask = torch.ones(2, 4, 108, dtype=torch.bool)
    x = torch.randn(2, 4, 108)
    later = x.clone()
    later[:, 2:] += 1.0
    t = torch.tensor([10, 20])
    a, b = model.head(x, mask, t, cond), model.head(later, mask, t, cond)
    torch.testing.assert_close(a[:, :2], b[:, :2])
    assert not torch.allclose(a[:, 2:], b[:, 2:])


@pytest.mark.parametrize(("head", "objective"), HEADS)
def test_sample_is_a_denormalised_masked_chunk(head, objective):
    model = randomised(AdvDexPolicy(tiny(action_head=head, objective=objective), make_stats(), DOMAINS)).eval()
    batch = make_batch()
    args = (batch["image"], batch["instruction"], batch["state"], batch["state_mask"])
    chunk = model.sample(*args, generator=torch.Generator().manual_seed(0))
    assert chunk.shape == (4, 4, 108) and chunk.dtype == torch.float32 and torch.isfinite(chunk).all()
    assert torch.equal(chunk[..., 54:], torch.zeros_like(chunk[..., 54:]))
    assert torch.equal(chunk, model.sample(*args, generator=torch.Generator().manual_seed(0)))
    assert not torch.equal(chunk, model.sample(*args, generator=torch.Generator().manual_seed(1)))


def test_classifier_free_guidance():
    with pytest.raises(InputError, match="cfg_dropout"):
        tiny(cfg_scale=2.0)
    model = randomised(AdvDexPolicy(tiny(cfg_dropout=0.5, cfg_scale=3.0), make_stats(), DOMAINS)).eval()
    batch = make_batch()
    z = model.encode(batch["image"], batch["instruction"])
    state = model.state_input(batch["state"], batch["state_mask"])
    mask = model.action_mask(batch["state_mask"])
    guided = model.denoise(z, state, mask, torch.Generator().manual_seed(0), steps=1)
    # by hand: one DDIM step from t = 0 (to abar = 1: x0 itself) with the x0 estimate u + 3 (c - u)
    x = torch.randn(4, 4, 108, generator=torch.Generator().manual_seed(0))
    m, t = mask[:, None].expand(-1, 4, -1), torch.zeros(4, dtype=torch.long)
    out_c = model.head(x, m, t, model.head.condition(z, state))
    out_u = model.head(x, m, t, model.head.condition(z, state, torch.ones(4, dtype=torch.bool)))
    torch.testing.assert_close(guided, (out_u + 3.0 * (out_c - out_u)).clamp(-5, 5))
    model.train().zero_grad()
    torch.manual_seed(0)
    model.losses(batch)["loss"].backward()
    assert model.head.null_cond.grad.abs().sum() > 0  # dropped samples train the null condition


def test_refuses_to_run_without_stats():
    for bad, message in [
        (None, "stats are required"),
        ({"mean": [0.0] * 10, "std": [1.0] * 10, "count": [1] * 10}, "list of 108"),
        ({"mean": [None] * 108, "std": [None] * 108, "count": [0] * 108}, "no slot was ever observed"),
        ({"mean": [None] * 108, "std": [1.0] * 108, "count": [3] * 108}, "slot 0 has count 3"),
    ]:
        with pytest.raises(InputError, match=message):
            AdvDexPolicy(tiny(), bad, DOMAINS)
    with pytest.raises(InputError, match="distinct"):
        AdvDexPolicy(tiny(), make_stats(), ["a", "a"])


def test_normalizer_round_trip_and_floor():
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 0.5, size=(200, 108)).astype(np.float32)
    x[:, 5] = 0.25  # a slot that never moves
    mask = np.ones_like(x, bool)
    mask[:, 100:] = False
    norm = Normalizer(masked_stats(x, mask))
    y = norm.normalize(torch.from_numpy(x))
    torch.testing.assert_close(norm.denormalize(y), torch.from_numpy(x), atol=1e-5, rtol=0)
    observed = y[:, norm.observed]
    assert observed.mean().abs().max() < 1e-4
    assert (observed.std(0, unbiased=False)[torch.arange(100) != 5] - 1).abs().max() < 1e-3
    assert norm.std[5] == STD_FLOOR and torch.all(y[:, 5] == 0)
    assert norm.observed.sum() == 100 and torch.equal(norm.std[100:], torch.ones(8))


def test_combine_stats_equals_the_stats_of_the_concatenation():
    rng = np.random.default_rng(4)
    parts = [rng.normal(k, 1 + k, size=(30 + 20 * k, 108)).astype(np.float32) for k in range(2)]
    masks = [rng.random(p.shape) > 0.3 for p in parts]
    masks[1][:, 7] = False
    masks[0][:, 9] = masks[1][:, 9] = False
    combined = combine_stats([masked_stats(p, m) for p, m in zip(parts, masks, strict=True)])
    direct = masked_stats(np.concatenate(parts), np.concatenate(masks))
    assert combined["count"] == direct["count"] and combined["mean"][9] is None
    for key in ("mean", "std", "min", "max"):
        got = np.array([v for v in combined[key] if v is not None])
        np.testing.assert_allclose(got, [v for v in direct[key] if v is not None], rtol=1e-5, atol=1e-6)


def test_sentence_encoder_is_cached_and_unit_norm():
    encoder = SentenceEncoder()
    out = encoder.encode(["pick up the red ball", "open the drawer", "pick up the red ball"])
    assert out.shape == (3, 384) and not out.is_inference()
    torch.testing.assert_close(out.norm(dim=-1), torch.ones(3))
    assert torch.equal(out[0], out[2]) and not torch.allclose(out[0], out[1])
    assert {"pick up the red ball", "open the drawer"} <= set(text._CACHE)
    with pytest.raises(InputError, match="text_model"):
        SentenceEncoder("bert-base-uncased")


def test_images_of_another_size_are_resized():
    model = AdvDexPolicy(tiny(), make_stats(), DOMAINS)
    z = model.encode(torch.randint(0, 256, (2, 24, 20, 3), dtype=torch.uint8), ["a", "b"])
    assert z.shape == (2, model.cognition_dim)
    with pytest.raises(InputError, match="uint8"):
        model.encode(torch.zeros(2, 16, 16, 3), ["a", "b"])


def test_parameter_groups_partition_the_model():
    model = AdvDexPolicy(tiny(), make_stats(), DOMAINS)
    backbone, head = model.backbone_parameters(), model.head_parameters()
    assert {id(p) for p in backbone}.isdisjoint(id(p) for p in head)
    assert {id(p) for p in backbone + head} == {id(p) for p in model.parameters()}


@pytest.mark.parametrize(("head", "backbone"), [("dit", "tiny"), ("causal", "tiny"), ("dit", "cnn")])
def test_count_flops_matches_torch_flop_counter(head, backbone):
    model = AdvDexPolicy(tiny(action_head=head, backbone=backbone, keypoints=8), make_stats(), DOMAINS)
    batch = make_batch()
    model.backbone.text.encode(batch["instruction"])  # the frozen encoder's embeddings are cached
    with FlopCounterMode(display=False) as counter:
        model.losses(batch, adv_lambda=0.5)
    assert count_flops(model.config, 4) == counter.get_total_flops()


@pytest.mark.parametrize("backbone", ["tiny", "cnn"])
def test_each_tiny_backbone_trains_and_samples(backbone):
    model = randomised(AdvDexPolicy(tiny(backbone=backbone, keypoints=8), make_stats(), DOMAINS))
    batch = make_batch()
    model.losses(batch)["loss"].backward()
    grads = [p.grad for p in model.backbone.parameters() if p.requires_grad]
    assert all(g is not None for g in grads) and sum(float(g.abs().sum()) for g in grads) > 0
    chunk = model.eval().sample(batch["image"], batch["instruction"], batch["state"], batch["state_mask"])
    assert chunk.shape == (4, 4, 108) and torch.isfinite(chunk).all()


def test_spatial_softmax_keypoints_are_where_the_map_peaks():
    """The keypoint of a feature map is its softmax-weighted mean position: with a map that is the image itself
    (a 1 x 1 readout for the CNN) and a sharp softmax, the centre of the one bright square, in [-1, 1] from the
    left / top edge; moving the square moves its keypoint with it."""
    from advdex_policy.backbone import KeypointTokens

    tokens = KeypointTokens(8, 1)
    tokens.cnn = nn.Conv2d(3, 1, 1)
    with torch.no_grad():
        tokens.cnn.weight.fill_(1 / 3)
        tokens.cnn.bias.zero_()
        tokens.temperature.fill_(5.0)  # e^5: a square of value 1 on -1 takes all but e^-296 of the weight
        images = -torch.ones(2, 3, 32, 32)
        images[0, :, 12:20, 4:12] = 1  # rows 12..19, columns 4..11: centre (7.5, 15.5)
        images[1, :, 2:6, 20:30] = 1  # centre (24.5, 3.5)
        found = tokens.coordinates(images)[:, 0]
        assert tokens(images).shape == (2, 1, 8)
    expected = torch.tensor([[7.5, 15.5], [24.5, 3.5]]) / 31 * 2 - 1
    torch.testing.assert_close(found, expected, atol=1e-5, rtol=0)
