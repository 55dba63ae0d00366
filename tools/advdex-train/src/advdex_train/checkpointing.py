"""Training checkpoints (docs/policy.md, "Checkpoints"): the policy's checkpoint (advdex_policy.save_checkpoint,
written to a temporary sibling and renamed into place) plus ``training_state/`` and ``metrics.jsonl``.

training_state/ holds ``optimizer.safetensors`` (every tensor of the AdamW state, as ``<param>.<name>``) and
``state.json`` (step, param groups, scheduler, seed and world size). The data order and the per-step torch
generator are functions of (seed, rank, step) (see advdex_train.data and advdex_train.loop), so these are all
the RNG state an exact resume needs. The metrics of a running job are appended to ``<out>.metrics.jsonl`` beside
the checkpoint; every checkpoint holds a copy up to its step, and the side file is removed when training ends."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import torch
from safetensors.torch import save_file

from advdex_common.errors import InputError
from advdex_common.loaders import load_json
from advdex_policy import AdvDexPolicy, load_checkpoint, save_checkpoint
from advdex_policy.checkpoint import EMA_PREFIX, check_shapes, load_safetensors

STATE_FORMAT = "advdex-training-state"
_STATE_KEYS = {"step", "param_groups", "scheduler"}


class MetricsLog:
    """The live ``<out>.metrics.jsonl``: starts from a resumed checkpoint's lines (or empty), one JSON line per
    logging step, flushed at once."""

    def __init__(self, out: Path, lines: list[str] | None = None):
        self.path = out.with_name(out.name + ".metrics.jsonl")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text("".join(line.rstrip("\n") + "\n" for line in lines or []))

    def append(self, record: dict) -> None:
        with open(self.path, "a") as f:
            f.write(json.dumps(record) + "\n")

    def close(self) -> None:
        """The run is complete: its checkpoint holds every line."""
        self.path.unlink(missing_ok=True)


@dataclass
class Resumed:
    """What ``--resume`` restores: the checkpoint's config, live model, EMA weights, optimiser state, metrics."""

    directory: Path
    config: dict
    model: AdvDexPolicy
    ema: dict[str, torch.Tensor]
    optimizer: dict[str, torch.Tensor]
    state: dict
    metrics: list[str]


def write(
    out: Path,
    model: AdvDexPolicy,
    *,
    ema: dict,
    extra_config: dict,
    metrics: MetricsLog,
    optimizer: torch.optim.Optimizer,
    scheduler,
    step: int,
    seed: int,
    world: int,
) -> None:
    """Write the checkpoint directory ``out`` atomically (an old one is replaced only at the final rename)."""

    def training_state(directory: Path) -> None:
        tensors, groups = _optimizer_tensors(optimizer)
        save_file(tensors, directory / "optimizer.safetensors", metadata={"format": STATE_FORMAT})
        state = {
            "format": STATE_FORMAT,
            "step": step,
            "seed": seed,
            "world_size": world,
            "param_groups": groups,
            "scheduler": scheduler.state_dict(),
        }
        (directory / "state.json").write_text(json.dumps(state, indent=1) + "\n")

    save_checkpoint(
        out, model, ema_state=ema, extra_config=extra_config, metrics_path=metrics.path, training_state=training_state
    )


def read_config(directory: str) -> dict:
    """config.json of a training checkpoint, with its train section (read_state verifies every file)."""
    try:
        config = json.loads((Path(directory) / "config.json").read_text())
    except (OSError, ValueError):
        config = None
    if not isinstance(config, dict) or not isinstance(config.get("train"), dict) or "recipe" not in config:
        raise InputError(f"{directory}: not a training checkpoint of advdex-train (config.json has no train section)")
    return config


def read_state(directory: str) -> Resumed:
    """Everything --resume needs from a checkpoint directory; InputError when something is missing or altered."""
    root = Path(directory)
    model = load_checkpoint(root, use_ema=False)  # verifies every file against MANIFEST.json
    config = read_config(directory)
    state_path, tensors_path = root / "training_state" / "state.json", root / "training_state" / "optimizer.safetensors"
    if not state_path.is_file() or not tensors_path.is_file():
        raise InputError(f"{directory}: training_state/ is missing; this checkpoint cannot be resumed")
    state = load_json(state_path, "training state")
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT or not _STATE_KEYS <= set(state):
        raise InputError(f"{directory}: training_state/state.json is not an {STATE_FORMAT} file")
    weights = load_safetensors(root / "model.safetensors")
    ema = {k[len(EMA_PREFIX) :]: v for k, v in weights.items() if k.startswith(EMA_PREFIX)}
    metrics = (root / "metrics.jsonl").read_text().splitlines()
    return Resumed(root, config, model.train(), ema, load_safetensors(tensors_path), state, metrics)


def restore_optimizer(resumed: Resumed, optimizer: torch.optim.Optimizer, scheduler) -> int:
    """Load the optimiser and scheduler states saved by ``write``; returns the step to continue from."""
    _check_state(resumed.directory, resumed.state, optimizer, scheduler)
    groups = resumed.state["param_groups"]
    params = [p for group in optimizer.param_groups for p in group["params"]]
    per_param: dict[int, dict] = {}
    for key, tensor in resumed.optimizer.items():
        index, _, name = key.partition(".")
        if not index.isdigit() or int(index) >= len(params):
            raise InputError(f"{resumed.directory}: optimizer.safetensors has tensor {key!r}, not one of this model's")
        per_param.setdefault(int(index), {})[name] = tensor
    for index, entry in per_param.items():  # AdamW's moments have their parameter's shape
        moments = {f"{index}.{name}": tensor for name, tensor in entry.items() if name != "step"}
        expected = dict.fromkeys(moments, params[index])
        check_shapes(f"{resumed.directory}: optimizer.safetensors", moments, expected, f"parameter {index}")
    device = next(iter(optimizer.param_groups[0]["params"])).device
    state = {i: {k: v.to(device) if k != "step" else v for k, v in s.items()} for i, s in per_param.items()}
    optimizer.load_state_dict({"state": state, "param_groups": [{**g, "betas": tuple(g["betas"])} for g in groups]})
    scheduler.load_state_dict(resumed.state["scheduler"])
    return int(resumed.state["step"])


def _check_state(directory: Path, state: dict, optimizer: torch.optim.Optimizer, scheduler) -> None:
    """InputError unless state.json fits this run: its step a count, its param groups this optimiser's (the same
    parameter indices in order: other indices would leave some moments unloaded without a word) and its groups
    and scheduler state shaped like this run's own, every number finite."""
    where = f"{directory}: training_state/state.json"
    step = state["step"]
    if not isinstance(step, int) or isinstance(step, bool) or step < 0:
        raise InputError(f"{where}: step is {step!r}; expected a count of optimisation steps")
    groups, own = state["param_groups"], optimizer.state_dict()["param_groups"]
    _check_like(where, "param_groups", groups, own)
    for k, (group, mine) in enumerate(zip(groups, own, strict=True)):
        if group["params"] != mine["params"]:
            raise InputError(f"{where}: param_groups[{k}] does not fit this model's parameter group {k}")
    _check_like(where, "scheduler", state["scheduler"], scheduler.state_dict())


def _check_like(where: str, name: str, saved, own) -> None:
    """``saved`` has the structure of ``own`` (the same keys, lengths and kinds), with finite numbers where
    ``own`` has numbers; leaves of other kinds (None, strings) are not checked."""
    if isinstance(own, dict):
        if not isinstance(saved, dict) or set(saved) != set(own):
            raise InputError(f"{where}: {name} does not have this run's keys")
        for key, value in own.items():
            _check_like(where, f"{name}.{key}", saved[key], value)
    elif isinstance(own, list | tuple):
        if not isinstance(saved, list | tuple) or len(saved) != len(own):
            raise InputError(f"{where}: {name} has {_count(saved)}; expected {len(own)} entries")
        for k, (value, mine) in enumerate(zip(saved, own, strict=True)):
            _check_like(where, f"{name}[{k}]", value, mine)
    elif isinstance(own, bool):
        if not isinstance(saved, bool):
            raise InputError(f"{where}: {name} is {saved!r}; expected true or false")
    elif isinstance(own, int | float) and not (
        isinstance(saved, int | float) and not isinstance(saved, bool) and math.isfinite(saved)
    ):
        raise InputError(f"{where}: {name} is {saved!r}; expected a finite number")


def _count(value) -> str:
    return f"{len(value)} entries" if isinstance(value, list | tuple) else f"a {type(value).__name__}"


def _optimizer_tensors(optimizer: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], list[dict]]:
    saved = optimizer.state_dict()
    tensors = {
        f"{i}.{name}": value.detach().cpu().contiguous()
        for i, entry in saved["state"].items()
        for name, value in entry.items()
    }
    return tensors, saved["param_groups"]
