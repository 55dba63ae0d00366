"""A tiny store is overfit; the checkpoint round trip gives the same predictions; manifest, versions, EMA and
atomic writes; CheckpointPolicy drives the result through the Policy interface."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
import torch
from torch.utils.data import default_collate

from advdex_common.errors import InputError
from advdex_common.store import Episode, WindowDataset, write_store
from advdex_common.store.actions import policy_stats
from advdex_policy import (
    AdvDexPolicy,
    CheckpointPolicy,
    Policy,
    PolicyConfig,
    load_checkpoint,
    save_checkpoint,
)
from advdex_policy.checkpoint import _digest

DOMAINS = ["dexh13", "human_glove"]
STEPS = 400


def episode(k: int, rng: np.random.Generator, frames: int = 12) -> Episode:
    """A wrist (9 slots) moving along a smooth, episode-specific curve; noise images."""
    t = np.linspace(0, 1, frames)[:, None]
    jaas = np.zeros((frames, 108), np.float32)
    jaas[:, :9] = np.sin(2 * np.pi * (t * (1 + k) + np.arange(9) / 9)) * 0.5 + 0.1 * k
    mask = np.zeros((frames, 108), bool)
    mask[:, :9] = True
    image = rng.integers(0, 256, (frames, 16, 16, 3), dtype=np.uint8)
    return Episode(
        jaas=jaas,
        jaas_mask=mask,
        native=jaas[:, :19].copy(),
        domain=DOMAINS[1 - k],
        task="toy",
        instruction=["pick up the red ball", "open the drawer"][k],
        image=image,
    )


@pytest.fixture(scope="module")
def windows(tmp_path_factory) -> tuple[WindowDataset, dict]:
    rng = np.random.default_rng(0)
    url = write_store(
        str(tmp_path_factory.mktemp("store") / "toy.zarr"),
        [episode(k, rng) for k in range(2)],
        embodiment="dexh13",
        fps=10.0,
    )
    dataset = WindowDataset(url, horizon=4)
    batch = default_collate([dataset[i] for i in range(len(dataset))])
    batch["domain"] = torch.tensor([DOMAINS.index(d) for d in batch["domain"]])
    return dataset, batch


def config(**overrides) -> PolicyConfig:
    sizes = dict(image_size=16, patch_size=8, vit_dim=32, vit_depth=1, vit_heads=2, fuse_depth=1, horizon=4)
    sizes.update(dit_dim=64, dit_depth=2, dit_heads=2, disc_hidden=32)
    return PolicyConfig(**{**sizes, **overrides})


def sample(model: AdvDexPolicy, batch: dict, seed: int = 0) -> torch.Tensor:
    args = (batch["image"], batch["instruction"], batch["state"], batch["state_mask"])
    return model.sample(*args, generator=torch.Generator().manual_seed(seed))


@pytest.fixture(scope="module")
def trained(windows) -> tuple[AdvDexPolicy, float, float]:
    """The tiny store overfit: (model, MSE before, MSE after), each MSE averaged over 8 seeded draws."""
    dataset, batch = windows
    torch.manual_seed(0)
    model = AdvDexPolicy(config(), policy_stats(dataset.store, config().horizon), DOMAINS)

    def mse() -> float:
        state = torch.get_rng_state()
        torch.manual_seed(123)
        with torch.no_grad():
            value = float(np.mean([model.losses(batch)["loss_mse"].item() for _ in range(8)]))
        torch.set_rng_state(state)
        return value

    before = mse()
    optimizer = torch.optim.AdamW(model.parameters(), lr=3e-3, weight_decay=0.0)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, STEPS)
    for _ in range(STEPS):
        loss = model.losses(batch, adv_lambda=0.1)["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()
    return model.eval(), before, mse()


def test_overfit_a_tiny_store(trained, windows):
    model, before, after = trained
    _, batch = windows
    assert before / after >= 10, (before, after)
    active = batch["action_mask"] & ~batch["is_pad"][..., None]
    error = ((sample(model, batch) - batch["action"]).abs() / model.normalizer.std)[active]
    assert error.mean() < 0.35, error.mean()  # in standard deviations of each slot


def test_the_overfit_policy_beats_holding_still(trained, windows):
    """On the windows it learned, the sampled chunks are far closer to the actions than the trivial baseline, the
    state repeated over the chunk."""
    model, _, _ = trained
    _, batch = windows
    active = batch["action_mask"] & ~batch["is_pad"][..., None]
    hold = batch["state"][:, None].expand_as(batch["action"])
    model_error = (sample(model, batch) - batch["action"]).abs()[active].mean()
    hold_error = (hold - batch["action"]).abs()[active].mean()
    assert model_error < 0.3 * hold_error, (model_error, hold_error)


def test_the_chunk_depends_on_the_image_and_on_the_state(trained, windows):
    """With the sampler's noise fixed, another image (through z_t) or another state (s_t) changes the action
    expert's output, the normalised chunk before the state is added back to relative offsets: it reads both."""
    model, _, _ = trained
    _, batch = windows
    noise = torch.randn(len(batch["state"]), model.config.horizon, 108, generator=torch.Generator().manual_seed(0))
    mask = model.action_mask(batch["state_mask"], batch["state_mask"])

    def output(images, state):
        z = model.encode(images, batch["instruction"])
        return model.denoise(z, model.state_input(state, batch["state_mask"]), mask, noise=noise)[:, :, :9]

    base = output(batch["image"], batch["state"])
    for other in (output(batch["image"].flip(0), batch["state"]), output(batch["image"], batch["state"] + 0.3)):
        assert (other - base).abs().mean() > 0.05, (other - base).abs().mean()  # in standard deviations


def test_save_load_same_predictions(trained, windows, tmp_path):
    model, _, _ = trained
    _, batch = windows
    path = save_checkpoint(tmp_path / "ckpt", model, ema_state=None, extra_config={"recipe": "advdex"})
    files = sorted(p.relative_to(path).as_posix() for p in path.rglob("*") if p.is_file())
    assert files == ["MANIFEST.json", "config.json", "domains.json", "metrics.jsonl", "model.safetensors", "stats.json"]
    config_json = json.loads((path / "config.json").read_text())
    assert config_json["recipe"] == "advdex" and config_json["jaas_version"] == 1 and config_json["store_version"] == 2
    assert config_json["policy"] == model.config.to_dict()
    loaded = load_checkpoint(path)
    assert loaded.domains == DOMAINS and not loaded.training
    assert torch.equal(sample(loaded, batch), sample(model, batch))


def test_ema_weights_and_training_state(trained, tmp_path):
    model, _, _ = trained
    ema = {k: v + 1.0 for k, v in model.state_dict().items() if k.startswith("head.final_layer")}
    metrics = tmp_path / "metrics.jsonl"
    metrics.write_text('{"step": 1, "loss": 0.5}\n')

    def write_state(directory):
        (directory / "step.json").write_text('{"step": 400}')

    path = save_checkpoint(
        tmp_path / "ckpt", model, ema_state=ema, extra_config={}, metrics_path=metrics, training_state=write_state
    )
    manifest = json.loads((path / "MANIFEST.json").read_text())["files"]
    assert "training_state/step.json" in manifest and (path / "metrics.jsonl").read_text() == metrics.read_text()
    weight = "head.final_layer.linear.weight"
    torch.testing.assert_close(load_checkpoint(path).state_dict()[weight], ema[weight])
    torch.testing.assert_close(load_checkpoint(path, use_ema=False).state_dict()[weight], model.state_dict()[weight])
    with pytest.raises(ValueError, match="not in the model"):
        save_checkpoint(tmp_path / "bad", model, ema_state={"nope": torch.zeros(1)}, extra_config={})
    with pytest.raises(ValueError, match="redefine"):
        save_checkpoint(tmp_path / "bad", model, ema_state=None, extra_config={"policy": {}})


def test_load_refuses_damaged_or_foreign_checkpoints(trained, tmp_path):
    model, _, _ = trained
    path = save_checkpoint(tmp_path / "ckpt", model, ema_state=None, extra_config={})
    stats = path / "stats.json"
    original = stats.read_text()
    stats.write_text(original.replace("0", "1", 1))
    with pytest.raises(InputError, match="stats.json does not match its sha256"):
        load_checkpoint(path)
    stats.write_text(original)
    config_path = path / "config.json"
    config_json = json.loads(config_path.read_text())
    config_path.write_text(json.dumps({**config_json, "jaas_version": 2}))
    manifest = json.loads((path / "MANIFEST.json").read_text())
    manifest["files"]["config.json"] = _digest(config_path)
    (path / "MANIFEST.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError, match="jaas_version 2, expected 1"):
        load_checkpoint(path)
    (path / "MANIFEST.json").unlink()
    with pytest.raises(InputError, match="MANIFEST.json is missing"):
        load_checkpoint(path)
    with pytest.raises(InputError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "nowhere")


def test_save_is_atomic(trained, tmp_path):
    model, _, _ = trained
    path = save_checkpoint(tmp_path / "ckpt", model, ema_state=None, extra_config={"run": 1})
    save_checkpoint(path, model, ema_state=None, extra_config={"run": 2})  # replaced at the final rename
    assert json.loads((path / "config.json").read_text())["run"] == 2

    def fail(directory):
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError, match="killed"):
        save_checkpoint(tmp_path / "other", model, ema_state=None, extra_config={}, training_state=fail)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt"]
    shutil.copytree(path, tmp_path / ".ckpt.old-123-abcd")  # a save killed between its two renames left this
    save_checkpoint(path, model, ema_state=None, extra_config={"run": 3})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt"]


def test_checkpoint_policy_acts(trained, windows, tmp_path):
    model, _, _ = trained
    dataset, _ = windows
    path = save_checkpoint(tmp_path / "ckpt", model, ema_state=None, extra_config={})
    policy = CheckpointPolicy(path, seed=3)
    assert isinstance(policy, Policy)
    item = dataset[5]
    observation = {k: item[k] for k in ("image", "state", "state_mask", "instruction")}
    policy.reset("toy", item["instruction"])
    chunk, mask = policy.act(observation)
    assert chunk.shape == (4, 108) and chunk.dtype == np.float32 and mask.dtype == bool
    assert np.array_equal(mask, item["state_mask"]) and not chunk[:, ~mask].any()
    error = np.abs(chunk - item["action"])[:, mask] / model.normalizer.std[:9].numpy()
    assert math.isfinite(error.mean()) and error.mean() < 0.5
    again = policy.act(observation)[0]
    policy.reset("toy", item["instruction"])
    assert np.array_equal(policy.act(observation)[0], chunk) and not np.array_equal(again, chunk)
    with pytest.raises(InputError, match="uint8"):
        policy.act({**observation, "image": observation["image"].astype(np.float32)})
