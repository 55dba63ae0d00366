"""The throughput settings change speed, not results: images held in memory give the batches read from the store,
and bf16 autocast gives the fp32 loss within bf16's precision."""

import json

import numpy as np
import pytest
import torch
from tests.advdex_train.conftest import TINY, tiny_args
from tests.advdex_train.test_parts import mixture_of
from tests.conftest import invoke

from advdex_common.errors import InputError
from advdex_policy import AdvDexPolicy, PolicyConfig
from advdex_policy.device import autocast_dtype
from advdex_train.cli import main
from advdex_train.config import TrainConfig
from advdex_train.data import StepBatches


def test_images_held_in_memory_give_the_same_batches(stores):
    weights = {"human_glove": 2, "gripper": 1}
    on_disk = mixture_of(stores, weights, image_memory_bytes=0)
    held = mixture_of(stores, weights, image_memory_bytes=10**9)
    assert all(s.images is None for s in on_disk.sources) and all(s.images is not None for s in held.sources)
    for k in range(3):
        a, b = (StepBatches(m, batch=8, image_size=16, seed=0, rank=0, augment=True)[k] for m in (on_disk, held))
        assert a.keys() == b.keys()
        for key in a:
            assert a[key] == b[key] if key == "instruction" else torch.equal(a[key], b[key])


def test_images_over_the_budget_stay_on_disk(stores):
    mixture = mixture_of(stores, {"human_glove": 1}, image_memory_bytes=100)
    assert mixture.sources[0].images is None


def test_bf16_autocast_loss_agrees_with_fp32(stores):
    """One tiny batch, the same weights and noise: the losses agree to 3% (bf16 keeps 8 bits of mantissa, about
    0.4% per rounding; the loss sums many of them)."""
    mixture = mixture_of(stores, {"human_glove": 1, "gripper": 1}, horizon=TINY["horizon"])
    torch.manual_seed(0)
    model = AdvDexPolicy(PolicyConfig(**TINY, backbone="cnn"), mixture.stats, mixture.domains)
    batch = StepBatches(mixture, batch=16, image_size=16, seed=0, rank=0, augment=False)[0]
    losses = {}
    for dtype in (None, torch.bfloat16):
        torch.manual_seed(1)
        with torch.autocast("cpu", dtype=dtype, enabled=dtype is not None):
            out = model.losses(batch, 0.1)
        losses[dtype] = (float(out["loss_mse"]), float(out["loss"].detach()))
    assert np.allclose(losses[torch.bfloat16], losses[None], rtol=0.03)
    assert losses[torch.bfloat16] != losses[None]  # bf16 did run: the rounding shows


def test_precision_setting(monkeypatch):
    cpu = torch.device("cpu")
    assert autocast_dtype("fp32", cpu) is None
    assert autocast_dtype("bf16", cpu) is torch.bfloat16
    monkeypatch.setattr("advdex_policy.device.native_bf16", lambda device: False)
    assert autocast_dtype("auto", cpu) is None
    monkeypatch.setattr("advdex_policy.device.native_bf16", lambda device: True)
    assert autocast_dtype("auto", cpu) is torch.bfloat16
    with pytest.raises(InputError, match="train.precision must be one of auto, fp32, bf16"):
        TrainConfig(precision="fp16")
    with pytest.raises(InputError, match="image_memory_gb"):
        TrainConfig(image_memory_gb=-1)


def test_a_bf16_run_trains_and_records_its_precision(stores, tmp_path):
    """The bf16 code path of the loop (the CUDA default) end to end on the CPU: it trains, logs finite losses and
    config.json records the setting."""
    out = tmp_path / "bf16"
    code, _, err = invoke(
        main, *tiny_args(stores["human_glove"], steps=3, out=out, extra=["--set=train.precision=bf16"])
    )
    assert code == 0, err
    config = json.loads((out / "config.json").read_text())
    assert config["train"]["precision"] == "bf16"
    lines = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert lines and all(np.isfinite(line["loss"]) for line in lines)


@pytest.mark.long
def test_a_compiled_run_trains_and_its_checkpoint_loads(stores, tmp_path):
    """train.compile (about a minute of compilation, so in make long): the parameter names stay, so the
    checkpoint loads into an uncompiled policy."""
    from advdex_policy import load_checkpoint

    out = tmp_path / "compiled"
    args = tiny_args(
        stores["human_glove"], steps=3, out=out, extra=["--set=train.compile=true", "--set=policy.backbone=cnn"]
    )
    code, _, err = invoke(main, *args)
    assert code == 0, err
    assert load_checkpoint(out).config.backbone == "cnn"
