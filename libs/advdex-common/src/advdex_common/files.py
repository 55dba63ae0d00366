"""Atomic file outputs (docs/conventions.md): written to a temporary sibling, renamed into place when complete."""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Callable
from pathlib import Path

from advdex_common.errors import InputError


def check_new(path: Path | None, overwrite: bool) -> None:
    """InputError if ``path`` exists and may not be overwritten."""
    if path is not None and Path(path).exists() and not overwrite:
        raise InputError(f"{path} already exists (pass --overwrite to replace it)")


def write_atomic(path: Path, write: Callable[[Path], None], overwrite: bool = True) -> Path:
    """``write(tmp)`` on a temporary sibling ``.<name>.tmp-<pid>-<random>``, then rename it to ``path``; a run
    killed at any point leaves either the old file or the complete new one."""
    path = Path(path)
    check_new(path, overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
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
