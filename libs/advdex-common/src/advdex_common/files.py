"""Atomic file outputs (docs/conventions.md): written to a temporary sibling, renamed into place when complete."""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Callable
from pathlib import Path

import numpy as np

from advdex_common.errors import InputError


def exists_error(name: object, alternative: str = "") -> InputError:
    """The error for an output that is already there and may not be replaced: ``<name> exists; pass --overwrite
    to replace it`` (then `` (or <alternative>)`` when given)."""
    also = f" (or {alternative})" if alternative else ""
    return InputError(f"{name} exists; pass --overwrite to replace it{also}")


def check_new(path: Path | None, overwrite: bool) -> None:
    """InputError if ``path`` exists and may not be overwritten."""
    if path is not None and Path(path).exists() and not overwrite:
        raise exists_error(path)


def temporary_name(name: str, tag: str = "tmp", suffix: str = "") -> str:
    """The hidden name an output is built under beside its final ``name``, unique to this process:
    ``.<name>.<tag>-<pid>-<random><suffix>`` (renames within one folder are atomic)."""
    return f".{name}.{tag}-{os.getpid()}-{secrets.token_hex(4)}{suffix}"


def write_atomic(
    path: Path, write: Callable[[Path], None], overwrite: bool = True, *, keep_suffix: bool = False
) -> Path:
    """``write(tmp)`` on a temporary sibling ``.<name>.tmp-<pid>-<random>``, then rename it to ``path``; a run
    killed at any point leaves either the old file or the complete new one. ``keep_suffix`` ends the temporary's
    name in ``path``'s suffix instead, for writers that pick the format by it (ffmpeg)."""
    path = Path(path)
    check_new(path, overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    name = temporary_name(path.stem, suffix=path.suffix) if keep_suffix else temporary_name(path.name)
    tmp = path.with_name(name)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_text(path: Path, text: str, overwrite: bool = True) -> Path:
    return write_atomic(path, lambda tmp: tmp.write_text(text), overwrite)


def write_json(path: Path, payload, overwrite: bool = True) -> Path:
    return write_text(path, json.dumps(payload, indent=2) + "\n", overwrite)


def write_npz(path: Path, arrays: dict, overwrite: bool = True, *, compressed: bool = False) -> Path:
    """``arrays`` as an .npz at ``path`` (np.savez, or np.savez_compressed), atomically."""
    save = np.savez_compressed if compressed else np.savez

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as file:  # a file object: numpy would append ".npz" to the temporary's name
            save(file, **arrays)

    return write_atomic(path, write, overwrite)
