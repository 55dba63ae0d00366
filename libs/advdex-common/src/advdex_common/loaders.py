"""The one loader of the files the tools read (``.npz`` archives, JSON files): any decode error is an InputError
naming the path (exit 2, docs/conventions.md), never a traceback. Nothing is unpickled."""

from __future__ import annotations

import json
import os

import numpy as np

from advdex_common.errors import InputError


def load_npz(path: str | os.PathLike, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive (only ``keys`` when given), read without pickle."""
    path = os.fspath(path)
    try:
        loaded = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, expected a .npz file") from None
    except Exception as err:  # a text file, a truncated archive...: numpy and zipfile raise many types
        raise InputError(f"{path}: not a readable .npz file ({error_reason(err)})") from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise InputError(f"{path}: holds one .npy array, expected a .npz archive of named arrays (np.savez)")
    with loaded:
        return {key: _member(path, loaded, key) for key in loaded.files if keys is None or key in keys}


def _member(path: str, archive, key: str) -> np.ndarray:
    try:
        return archive[key]
    except ValueError as err:
        if "allow_pickle" in str(err):
            raise InputError(
                f"{path}: key {key!r} holds Python objects that need pickle, which is never loaded; "
                "save plain numeric arrays and strings (np.savez with arrays, not dicts or lists of objects)"
            ) from None
        raise InputError(f"{path}: key {key!r} cannot be read ({error_reason(err)})") from None
    except Exception as err:  # a damaged member: bad CRC, truncated data, zlib errors
        raise InputError(f"{path}: key {key!r} cannot be read ({error_reason(err)}); the file is damaged") from None


def load_json(path: str | os.PathLike, what: str = "JSON file"):
    """A JSON document; InputError when the file is missing, unreadable or not valid JSON."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as file:
            return json.load(file)
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except (OSError, ValueError) as err:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise InputError(f"{path}: not a readable {what} ({error_reason(err)})") from None


def error_reason(err: BaseException) -> str:
    """A decode error in one short line, for an InputError."""
    return f"{type(err).__name__}: {' '.join(str(err).split())}"[:200]
