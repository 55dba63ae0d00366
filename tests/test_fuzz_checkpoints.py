"""Fuzz: corrupt a tiny checkpoint of advdex-train (flip a byte, truncate, delete a file, wrong-typed, unknown or
NaN values in its JSON files, a tensor of the wrong shape) and run ``advdex-eval predict`` on it, or
``advdex-train --resume`` for its training state, in process. With the manifest left as it was any change must
be refused; with the manifest rehashed (a hand-edited or foreign checkpoint) every run must still exit 0 with
the intact result or exit 2 with one line naming the damaged checkpoint (tests/fuzz_contract.py).

A byte flip in a rehashed checkpoint stays in the JSON text or the safetensors header: flipped weights with a
matching manifest are another valid checkpoint, not a corruption anyone can detect."""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st
from safetensors.numpy import load_file, save_file
from tests.advdex_train.conftest import make_store, tiny_args
from tests.advdex_train.test_bad_checkpoints import rehash
from tests.conftest import invoke
from tests.fuzz_contract import check, quick_and_long

from advdex_eval.cli import main as advdex_eval
from advdex_train.cli import main as advdex_train

JSON_FILES = ("config.json", "stats.json", "domains.json", "training_state/state.json")
TENSOR_FILES = ("model.safetensors", "training_state/optimizer.safetensors")
WRONG_TYPES = ("x", None, [], {}, True)  # each a JSON value of another type than any number or name it replaces
CASES = sorted(
    [(name, how) for name in JSON_FILES for how in ("flip", "truncate", "delete", "types", "unknown_key", "nan")]
    + [(name, how) for name in TENSOR_FILES for how in ("flip", "truncate", "delete", "shape")]
    + [("MANIFEST.json", how) for how in ("flip", "truncate", "types")]
)
STEPS = 2  # the checkpoint's; --resume runs one more


def _leaves(value, path=()) -> list[tuple]:
    """The paths (keys and indexes) of every number, string, bool and null of a JSON document."""
    if isinstance(value, dict):
        return [leaf for key, item in value.items() for leaf in _leaves(item, (*path, key))]
    if isinstance(value, list):
        return [leaf for k, item in enumerate(value) for leaf in _leaves(item, (*path, k))]
    return [path]


def _dicts(value, path=()) -> list[tuple]:
    found = [path] if isinstance(value, dict) else []
    children = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    return found + [p for key, item in children for p in _dicts(item, (*path, key))]


def _set(document, path: tuple, value) -> None:
    for key in path[:-1]:
        document = document[key]
    document[path[-1]] = value


def _get(document, path: tuple):
    for key in path:
        document = document[key]
    return document


def edit_json(path: Path, how: str, pick: int, byte: int) -> None:
    """types: a leaf replaced by a value of another type; unknown_key: a key added to one of its objects; nan:
    a number replaced by NaN (Python's json writes and reads it)."""
    document = json.loads(path.read_text())
    if how == "unknown_key":
        where = _dicts(document)
        _get(document, where[pick % len(where)])["unexpected_key"] = byte % 100
    else:
        leaves = _leaves(document)
        if how == "nan":
            leaves = [p for p in leaves if isinstance(_get(document, p), int | float)] or leaves
        if not leaves:  # an empty document: nothing to edit
            return
        _set(document, leaves[pick % len(leaves)], math.nan if how == "nan" else WRONG_TYPES[byte % len(WRONG_TYPES)])
    path.write_text(json.dumps(document))


def _header_size(data: bytes) -> int:
    """The safetensors length prefix and JSON header: the part a flip damages without changing a weight."""
    return min(len(data), 8 + int.from_bytes(data[:8], "little"))


def corrupt(root: Path, name: str, how: str, pick: int, byte: int, rehashed: bool) -> None:
    path = root / name
    data = path.read_bytes()
    if how == "flip":
        flipped = bytearray(data)
        flipped[byte % (_header_size(data) if rehashed and name in TENSOR_FILES else len(data))] ^= 0xFF
        path.write_bytes(bytes(flipped))
    elif how == "truncate":
        path.write_bytes(data[: byte % len(data)])
    elif how == "delete":
        path.unlink()
    elif how == "shape":  # one tensor one element longer, flattened
        tensors = load_file(path)
        key = sorted(tensors)[pick % len(tensors)]
        tensors[key] = np.zeros(tensors[key].size + 1, tensors[key].dtype)
        save_file(tensors, path)
    else:
        edit_json(path, how, pick, byte)
    if rehashed and name != "MANIFEST.json" and path.exists():
        rehash(root)


def predicted(ckpt: Path, store: str, out: Path):
    """``advdex-eval predict``; its result is the predicted chunks (stdout only names the store written)."""
    shutil.rmtree(out, ignore_errors=True)
    result = invoke(
        advdex_eval, "predict", "--ckpt", ckpt, store, "--every", "6", "--out", out, "--threads", "1", "--quiet"
    )
    if result.code == 0:
        import zarr

        result.stdout = hashlib.sha256(np.asarray(zarr.open_group(str(out))["data/pred"][:]).tobytes()).hexdigest()
    return result


def resumed(ckpt: Path, _store: str, _out: Path):
    """``advdex-train --resume`` for one more step; its result is the weights it saves."""
    result = invoke(advdex_train, "--resume", ckpt, "--steps", str(STEPS + 1), "--quiet")
    if result.code == 0:
        result.stdout = hashlib.sha256((ckpt / "model.safetensors").read_bytes()).hexdigest()
    return result


def tool_for(name: str):
    return resumed if name.startswith("training_state/") else predicted


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> dict:
    """A checkpoint of a tiny policy after 2 steps, the store it predicts, and both tools' intact results."""
    root = tmp_path_factory.mktemp("pristine")
    store = make_store(root / "gripper.zarr", "gripper")
    ckpt = root / "ckpt"
    trained = invoke(advdex_train, *tiny_args(store, steps=STEPS, out=ckpt))
    assert trained.code == 0, trained.stderr
    intact = {}
    for tool in (predicted, resumed):
        copy = Path(shutil.copytree(ckpt, root / f"intact-{tool.__name__}"))
        result = tool(copy, store, root / "intact.pred.zarr")
        assert result.code == 0, result.stderr
        intact[tool.__name__] = result.stdout
    return {"ckpt": ckpt, "store": store, "intact": intact}


def fuzz(pristine, tmp_path_factory, case, rehashed, pick, byte) -> None:
    name, how = case
    where = tmp_path_factory.mktemp("case", numbered=True)
    ckpt = Path(shutil.copytree(pristine["ckpt"], where / "ckpt"))
    corrupt(ckpt, name, how, pick, byte, rehashed)
    tool = tool_for(name)
    check(tool(ckpt, pristine["store"], where / "out.pred.zarr"), pristine["intact"][tool.__name__], str(ckpt))


CASE = dict(
    case=st.sampled_from(CASES), rehashed=st.booleans(), pick=st.integers(0, 1000), byte=st.integers(0, 1 << 20)
)


test_fuzz_checkpoints_quick, test_fuzz_checkpoints_long = quick_and_long(fuzz, **CASE)
