"""Training: checkpoints reproduce the trained model, resume is exact, NaN stops, DDP keeps ranks in sync."""

import json
import os
import signal
import socket
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file
from tests.advdex_train.conftest import TINY, tiny_args
from tests.conftest import invoke

from advdex_policy import load_checkpoint
from advdex_train import loop
from advdex_train.cli import main
from advdex_train.config import MixtureEntry, TrainConfig
from advdex_train.data import draw, read_windows
from advdex_train.recipes import get_recipe


def tiny_run(stores, out, steps=4, **train) -> loop.Run:
    config = TrainConfig(**{"batch": 8, "warmup": 2, "probe_windows": 32, "workers": 0, "steps": steps, **train})
    mixture = [MixtureEntry(stores[d]) for d in ("human_glove", "gripper")]
    return loop.Run(recipe=get_recipe("ours"), train=config, policy=dict(TINY), mixture=mixture, out=out, quiet=True)


def predictions(model, mixture) -> torch.Tensor:
    batch = read_windows(mixture, draw(mixture, 6, np.random.default_rng(0)), model.config.image_size)
    return model.sample(
        batch["image"],
        batch["instruction"],
        batch["state"],
        batch["state_mask"],
        generator=torch.Generator().manual_seed(0),
    )


def test_checkpoint_reproduces_the_trained_model(stores, tmp_path):
    trainer = loop.Trainer(tiny_run(stores, tmp_path / "ckpt"), loop.distributed.setup("cpu"))
    outcome = trainer.fit()
    assert outcome.step == 4 and not outcome.interrupted
    live = load_checkpoint(outcome.checkpoint, use_ema=False)
    trainer.model.eval()
    torch.testing.assert_close(
        predictions(live, trainer.mixture), predictions(trainer.model, trainer.mixture), rtol=0, atol=0
    )
    ema = load_checkpoint(outcome.checkpoint, use_ema=True)
    for key, value in ema.state_dict().items():
        torch.testing.assert_close(value, trainer.ema.state[key], rtol=0, atol=0)
    assert json.loads((outcome.checkpoint / "domains.json").read_text()) == ["gripper", "human_glove"]
    lines = [json.loads(line) for line in (outcome.checkpoint / "metrics.jsonl").read_text().splitlines()]
    assert [line["step"] for line in lines] == [4]  # log_every 10: only the final step
    assert {"loss_mse", "loss_d", "disc_acc", "lambda", "lr", "grad_norm", "samples_per_s"} <= set(lines[0])
    assert lines[0]["probe_balanced_accuracy"] is not None  # the final step is an evaluation step
    assert not (tmp_path / "ckpt.metrics.jsonl").exists()  # the live log goes when training completes


def test_resume_after_interrupt_is_exact(monkeypatch, stores, tmp_path):
    args = ["--set=train.deterministic=true", "--save-every", "100", "--log-every", "1", "--eval-every", "3"]
    code, out, _ = invoke(
        main, *tiny_args(stores["human_glove"], stores["gripper"], steps=6, out=tmp_path / "straight", extra=args)
    )
    assert code == 0 and out.strip() == str(tmp_path / "straight")

    real_step = loop.Trainer._train_step

    def interrupted_at_3(self, step, batch):  # SIGTERM arrives during the third step
        if step == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return real_step(self, step, batch)

    monkeypatch.setattr(loop.Trainer, "_train_step", interrupted_at_3)
    code, out, _ = invoke(
        main, *tiny_args(stores["human_glove"], stores["gripper"], steps=6, out=tmp_path / "halves", extra=args)
    )
    assert code == 130 and out == ""
    assert json.loads((tmp_path / "halves" / "training_state" / "state.json").read_text())["step"] == 3
    monkeypatch.setattr(loop.Trainer, "_train_step", real_step)
    code, out, _ = invoke(main, "--resume", tmp_path / "halves", "--quiet")
    assert code == 0 and out.strip() == str(tmp_path / "halves")

    for name in ("model.safetensors", "training_state/optimizer.safetensors"):
        a, b = load_file(tmp_path / "straight" / name), load_file(tmp_path / "halves" / name)
        assert a.keys() == b.keys()
        for key in a:
            torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=f"{name} {key}")

    timing = ("time", "samples_per_s", "step_s", "data_wait_s")

    def metrics(run):
        lines = (tmp_path / run / "metrics.jsonl").read_text().splitlines()
        return [{k: v for k, v in json.loads(line).items() if k not in timing} for line in lines]

    assert metrics("straight") == metrics("halves")


def test_nan_stops_and_keeps_the_last_good_checkpoint(monkeypatch, stores, tmp_path):
    real_step = loop.Trainer._train_step

    def poisoned(self, step, batch):
        if step == 2:
            batch = {**batch, "action": torch.full_like(batch["action"], float("nan"))}
        return real_step(self, step, batch)

    monkeypatch.setattr(loop.Trainer, "_train_step", poisoned)
    args = tiny_args(
        stores["gripper"], stores["human_video"], steps=6, out=tmp_path / "nan", extra=["--save-every", "1"]
    )
    code, out, err = invoke(main, *args)
    assert code == 1 and out == ""
    assert err.strip().splitlines()[-1].startswith("error: the loss became NaN or infinite at step 3")
    assert json.loads((tmp_path / "nan" / "training_state" / "state.json").read_text())["step"] == 2
    load_checkpoint(tmp_path / "nan")  # complete and loadable


def _ddp_worker(rank: int, port: int, stores: dict, out: str, dump: str) -> None:
    from safetensors.torch import save_file

    os.environ.update(
        {
            "MASTER_ADDR": "127.0.0.1",
            "MASTER_PORT": str(port),
            "RANK": str(rank),
            "WORLD_SIZE": "2",
            "LOCAL_RANK": str(rank),
        }
    )
    torch.set_num_threads(1)
    info = loop.distributed.setup("cpu")
    try:
        trainer = loop.Trainer(tiny_run(stores, Path(out), steps=3), info)
        trainer.fit()
        save_file({k: v.contiguous() for k, v in trainer.model.state_dict().items()}, f"{dump}/rank{rank}.safetensors")
    finally:
        loop.distributed.teardown(info)


def test_two_process_gloo_ddp(stores, tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    args = (port, stores, str(tmp_path / "ddp"), str(tmp_path))
    torch.multiprocessing.start_processes(_ddp_worker, args=args, nprocs=2, start_method="fork")  # tests/ is no package
    a, b = load_file(tmp_path / "rank0.safetensors"), load_file(tmp_path / "rank1.safetensors")
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=key)
    lines = [json.loads(line) for line in (tmp_path / "ddp" / "metrics.jsonl").read_text().splitlines()]
    assert lines and all(np.isfinite(line["loss"]) for line in lines)
    assert json.loads((tmp_path / "ddp" / "config.json").read_text())["world_size"] == 2


@pytest.mark.parametrize("workers", [0, 2])
def test_batches_depend_only_on_seed_rank_and_step(stores, tmp_path, workers):
    from advdex_train.data import StepBatches, loader
    from advdex_train.mixture import open_mixture

    mixture = open_mixture(
        [MixtureEntry(stores[d]) for d in ("human_glove", "dexh13")],
        horizon=4,
        val_fraction=0.3,
        seed=0,
        keep_domain=lambda _: True,
        needs_images=True,
    )
    batches = StepBatches(mixture, batch=8, image_size=16, seed=3, rank=0, augment=True)
    got = list(loader(batches, 2, 5, workers))
    for k, batch in zip(range(2, 5), got, strict=True):
        expected = batches[k]
        assert batch["instruction"] == expected["instruction"]
        for key in ("image", "state", "action", "domain", "is_pad"):
            assert torch.equal(batch[key], expected[key]), key
    assert not torch.equal(got[0]["image"], got[1]["image"])


def test_a_state_history_policy_trains_on_aligned_windows(stores, tmp_path):
    """--set policy.state_history=3: the batches carry the two states before each window's (the windows'
    history, tests/common/test_store_windows.py), the run trains and its checkpoint records the setting."""
    from advdex_train.data import StepBatches
    from advdex_train.mixture import open_mixture

    mixture = open_mixture(
        [MixtureEntry(stores["human_glove"])],
        horizon=4,
        history=3,
        val_fraction=0.0,
        seed=0,
        keep_domain=lambda _: True,
        needs_images=True,
    )
    batch = StepBatches(mixture, batch=6, image_size=16, seed=0, rank=0, augment=False)[0]
    windows = mixture.sources[0].windows
    picks = draw(mixture, 6, np.random.default_rng([0, 0, 0]))[0][1]
    expected = np.stack([windows.window(int(e), int(t))["history"] for e, t in picks])
    assert batch["history"].shape == (6, 2, 108) and np.array_equal(batch["history"].numpy(), expected)
    out = tmp_path / "hist"
    code, _, err = invoke(
        main, *tiny_args(stores["human_glove"], steps=3, out=out, extra=["--set=policy.state_history=3"])
    )
    assert code == 0, err
    assert json.loads((out / "config.json").read_text())["policy"]["state_history"] == 3
