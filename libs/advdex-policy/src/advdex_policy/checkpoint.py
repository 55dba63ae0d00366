"""Checkpoints (docs/policy.md, "Checkpoints"): a directory written to a temporary sibling and renamed into place.

config.json (format, versions, every PolicyConfig field, plus the training tool's ``extra_config``),
model.safetensors (the weights; EMA weights under ``ema.``), stats.json, domains.json, metrics.jsonl,
training_state/ (written by the training tool's callback) and MANIFEST.json (sha256 and size of every other
file). Nothing is pickled; loading verifies the manifest and the JAAS version first.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_VERSION
from advdex_common.loaders import error_reason, load_json
from advdex_common.store.layout import STORE_VERSION
from advdex_policy.config import PolicyConfig
from advdex_policy.model import AdvDexPolicy

FORMAT = "advdex-checkpoint"
VERSION = 1
EMA_PREFIX = "ema."
REQUIRED = ("config.json", "model.safetensors", "stats.json", "domains.json", "metrics.jsonl")


def load_safetensors(path: str | os.PathLike, device: str = "cpu") -> dict[str, torch.Tensor]:
    """The tensors of a ``.safetensors`` file; InputError when it is missing, truncated or not one."""
    path = os.fspath(path)
    try:
        return load_file(path, device=device)
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except Exception as err:  # SafetensorError, OSError, header JSON errors
        raise InputError(f"{path}: not a readable .safetensors file ({error_reason(err)})") from None


def save_checkpoint(
    directory: str | os.PathLike,
    model: AdvDexPolicy,
    *,
    ema_state: dict[str, torch.Tensor] | None = None,
    extra_config: dict | None = None,
    metrics_path: str | os.PathLike | None = None,
    training_state: Callable[[Path], None] | None = None,
) -> Path:
    """Write ``model`` as a checkpoint at ``directory``: built in a temporary sibling, then renamed into place
    (a checkpoint already there is renamed aside just before and deleted after).

    ``ema_state``: EMA copies of (some of) the state-dict entries, saved as ``ema.<key>``; ``extra_config``:
    recipe, training hyper-parameters and input stores, merged into config.json; ``metrics_path``: a
    metrics.jsonl to copy (else an empty one); ``training_state``: called with the checkpoint's
    ``training_state/`` directory to fill it before the manifest is written. Returns the directory.
    """
    target = Path(directory)
    build = target.parent / f".{target.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    build.mkdir(parents=True)
    try:
        _write_json(build / "config.json", _config(model, extra_config or {}))
        save_file(_tensors(model, ema_state or {}), build / "model.safetensors", metadata={"format": FORMAT})
        _write_json(build / "stats.json", model.normalizer.stats)
        _write_json(build / "domains.json", model.domains)
        if metrics_path is not None:
            shutil.copyfile(metrics_path, build / "metrics.jsonl")
        else:
            (build / "metrics.jsonl").touch()
        if training_state is not None:
            (build / "training_state").mkdir()
            training_state(build / "training_state")
        files = sorted(p for p in build.rglob("*") if p.is_file())
        manifest = {rel.as_posix(): _digest(build / rel) for rel in (p.relative_to(build) for p in files)}
        _write_json(build / "MANIFEST.json", {"format": FORMAT, "version": VERSION, "files": manifest})
        _publish(build, target)
    except BaseException:
        shutil.rmtree(build, ignore_errors=True)
        raise
    return target


def load_checkpoint(directory: str | os.PathLike, *, use_ema: bool = True, map_location="cpu") -> AdvDexPolicy:
    """The policy of a checkpoint directory, in eval mode, with its EMA weights when it has them and
    ``use_ema``. Every file is checked against MANIFEST.json; any problem is one InputError line."""
    root = Path(directory)
    if not root.is_dir():
        raise InputError(f"{root}: no such checkpoint directory")
    manifest = _read_json(root, "MANIFEST.json")
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, dict) or manifest.get("format") != FORMAT:
        raise InputError(f"{root}: MANIFEST.json is not an {FORMAT} manifest")
    for name in REQUIRED:
        if name not in files:
            raise InputError(f"{root}: MANIFEST.json does not list {name}; the checkpoint is incomplete")
    for name, entry in files.items():
        if not (root / name).is_file():
            raise InputError(f"{root}: {name} is listed in MANIFEST.json but missing")
        if _digest(root / name) != entry:
            raise InputError(f"{root}: {name} does not match its sha256 in MANIFEST.json (changed after saving)")
    config = _read_json(root, "config.json")
    if config.get("format") != FORMAT or config.get("version") != VERSION:
        got = (config.get("format"), config.get("version"))
        raise InputError(f"{root}: config.json is {got}, expected format {FORMAT!r} version {VERSION}")
    if config.get("jaas_version") != JAAS_VERSION:
        got = config.get("jaas_version")
        raise InputError(f"{root}: config.json has jaas_version {got!r}, expected {JAAS_VERSION}")
    if not isinstance(config.get("policy"), dict):
        raise InputError(f"{root}: config.json has no policy section")
    model = _model(root, config["policy"], _read_json(root, "stats.json"), _read_json(root, "domains.json"))
    device = torch.device(map_location)
    tensors = load_safetensors(root / "model.safetensors", device=str(device))
    state = {k: v for k, v in tensors.items() if not k.startswith(EMA_PREFIX)}
    if use_ema:
        state.update({k[len(EMA_PREFIX) :]: v for k, v in tensors.items() if k.startswith(EMA_PREFIX)})
    check_shapes(f"{root}: model.safetensors", state, model.state_dict(), "the model config.json describes")
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise InputError(
            f"{root}: model.safetensors does not fit config.json: missing {missing[:3]}, unexpected {unexpected[:3]}"
        )
    return model.to(device).eval()


def _model(root: Path, policy: dict, stats, domains) -> AdvDexPolicy:
    """The untrained model that config.json, stats.json and domains.json describe. Their checks' messages get
    the checkpoint's path; a value of a wrong type that no check foresaw (a string for a number, a list for a
    name) fails inside the model's constructor, and is the same bad input."""
    try:
        return AdvDexPolicy(PolicyConfig.from_dict(policy), stats, domains, pretrained=False)
    except InputError as err:
        raise InputError(f"{root}: config.json / stats.json / domains.json: {err}") from None
    except (TypeError, ValueError, KeyError, IndexError, AttributeError) as err:
        raise InputError(
            f"{root}: config.json, stats.json or domains.json holds a value of the wrong type or size "
            f"({type(err).__name__}: {' '.join(str(err).split())[:160]})"
        ) from None


def check_shapes(where: str, saved: dict[str, torch.Tensor], expected: dict[str, torch.Tensor], whose: str) -> None:
    """InputError naming the first tensor (in ``expected``'s order) whose saved shape differs, with both shapes:
    ``load_state_dict`` would raise a RuntimeError listing every one instead."""
    for key, tensor in expected.items():
        if key in saved and tuple(saved[key].shape) != tuple(tensor.shape):
            raise InputError(
                f"{where}: tensor {key} has shape {tuple(saved[key].shape)}, but {whose} has "
                f"{tuple(tensor.shape)}: the weights do not fit"
            )


def _config(model: AdvDexPolicy, extra: dict) -> dict:
    config = {
        "format": FORMAT,
        "version": VERSION,
        "jaas_version": JAAS_VERSION,
        "store_version": STORE_VERSION,
        "policy": model.config.to_dict(),
        "cognition_dim": model.cognition_dim,
        "torch_version": torch.__version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    if model.config.hf_dir is None:
        config["text_encoder"] = {"package": model.backbone.text.name, "version": model.backbone.text.version}
    clash = sorted(set(config) & set(extra))
    if clash:
        raise ValueError(f"extra_config must not redefine {clash}")
    return {**config, **extra}


def _tensors(model: AdvDexPolicy, ema_state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The state dict and the EMA entries, contiguous on CPU, shared storage copied (safetensors refuses it)."""
    state = model.state_dict()
    unknown = sorted(set(ema_state) - set(state))
    if unknown:
        raise ValueError(f"ema_state has keys that are not in the model's state dict: {unknown[:3]}")
    out, seen = {}, set()
    items = [*state.items(), *((EMA_PREFIX + k, v) for k, v in ema_state.items())]
    for key, tensor in items:
        tensor = tensor.detach().cpu().contiguous()
        storage = tensor.untyped_storage().data_ptr()
        out[key] = tensor.clone() if storage in seen else tensor
        seen.add(storage)
    return out


def _publish(build: Path, target: Path) -> None:
    """Put the complete ``build`` in place of ``target``; the copy it replaces (and any an earlier save killed
    between its two renames left beside it) is removed, so a finished save leaves only ``target``."""
    if target.exists():
        target.rename(target.parent / f".{target.name}.old-{os.getpid()}-{secrets.token_hex(4)}")
    build.rename(target)
    for old in target.parent.glob(f".{target.name}.old-*"):
        shutil.rmtree(old, ignore_errors=True)


def _digest(path: Path) -> dict:
    sha = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            sha.update(block)
    return {"sha256": sha.hexdigest(), "bytes": path.stat().st_size}


def _write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=1) + "\n")


def _read_json(root: Path, name: str):
    if not (root / name).is_file():
        raise InputError(f"{root}: {name} is missing")
    return load_json(root / name, "checkpoint file")
