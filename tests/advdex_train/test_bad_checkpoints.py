"""A checkpoint whose weights do not fit its config.json, or whose training state is truncated or of the wrong
shapes (each with a MANIFEST.json that matches, as a hand-edited or foreign checkpoint has): ``--resume`` and
``load_checkpoint`` (what ``advdex-eval predict`` and ``trials`` call) exit 2 with one line, never a traceback."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file, save_file
from tests.advdex_train.conftest import tiny_args
from tests.conftest import invoke

from advdex_common.errors import InputError
from advdex_policy import load_checkpoint
from advdex_train.cli import main


@pytest.fixture(scope="module")
def trained(tmp_path_factory, stores) -> Path:
    out = tmp_path_factory.mktemp("ckpt") / "run"
    assert invoke(main, *tiny_args(stores["gripper"], steps=2, out=out)).code == 0
    return out


@pytest.fixture
def ckpt(trained, tmp_path) -> Path:
    return Path(shutil.copytree(trained, tmp_path / "ckpt"))


def rehash(root: Path) -> None:
    """Make MANIFEST.json match the edited files."""
    manifest = json.loads((root / "MANIFEST.json").read_text())
    for name in manifest["files"]:
        data = (root / name).read_bytes()
        manifest["files"][name] = {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data)}
    (root / "MANIFEST.json").write_text(json.dumps(manifest))


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def test_weights_that_do_not_fit_the_config(ckpt):
    config = json.loads((ckpt / "config.json").read_text())
    config["policy"]["dit_dim"] *= 2
    (ckpt / "config.json").write_text(json.dumps(config))
    rehash(ckpt)
    with pytest.raises(InputError, match=r"model.safetensors: tensor \S+ has shape \(\d+(, \d+)*\), but the model"):
        load_checkpoint(ckpt)  # advdex-eval predict and trials
    code, _, err = invoke(main, "--resume", ckpt, "--steps", "3", "--quiet")
    line = one_line(err)
    assert code == 2 and f"{ckpt}: model.safetensors: tensor" in line and "the weights do not fit" in line


@pytest.mark.parametrize(
    "name, message",
    [("optimizer.safetensors", "not a readable .safetensors file"), ("state.json", "not a readable training state")],
)
def test_truncated_training_state(ckpt, name, message):
    path = ckpt / "training_state" / name
    path.write_bytes(path.read_bytes()[:20])
    rehash(ckpt)
    code, _, err = invoke(main, "--resume", ckpt, "--steps", "3", "--quiet")
    assert code == 2 and f"{path}: {message}" in one_line(err)


def test_optimizer_state_of_other_shapes(ckpt):
    path = ckpt / "training_state" / "optimizer.safetensors"
    tensors = load_file(path)
    key = next(k for k in tensors if k.endswith(".exp_avg"))
    tensors[key] = torch.zeros(tensors[key].numel() + 1)
    save_file(tensors, path)
    rehash(ckpt)
    code, _, err = invoke(main, "--resume", ckpt, "--steps", "3", "--quiet")
    line = one_line(err)
    assert code == 2 and f"optimizer.safetensors: tensor {key} has shape ({tensors[key].numel()},)" in line


@pytest.mark.parametrize("field, value", [("params", float("nan")), ("lr", float("nan")), ("params", 10_000)])
def test_param_groups_that_are_not_this_optimiser_s(ckpt, field, value):
    path = ckpt / "training_state" / "state.json"
    state = json.loads(path.read_text())
    group = state["param_groups"][-1]
    if field == "params":
        group["params"][-1] = value  # a moment that would silently not be loaded
    else:
        group[field] = value
    path.write_text(json.dumps(state))
    rehash(ckpt)
    code, _, err = invoke(main, "--resume", ckpt, "--steps", "3", "--quiet")
    line = one_line(err)
    assert code == 2 and f"{ckpt}: training_state/state.json: param_groups[" in line, line
