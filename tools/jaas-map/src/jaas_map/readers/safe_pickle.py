"""Pickled numpy files read without running anyone's code: a restricted unpickler.

VITRA's episode annotations are ``np.save``-d dicts (a 0-d object array, read upstream with
``allow_pickle=True``), and MANO model files are pickles. A plain unpickler would import and call whatever the
file names; this one admits only what such files are made of: dicts, lists, tuples, strings, numbers (pickle
opcodes, no imports) and numpy arrays, dtypes and scalars (the few numpy functions that rebuild them). Any other
class or function in the file is refused with one line naming it, before anything of it runs.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path

import numpy as np

from advdex_common.errors import InputError

# (module, name) pairs a numpy pickle refers to, in numpy 1.x (numpy.core) and 2.x (numpy._core)
_NUMPY_GLOBALS = {
    (module, name)
    for core in ("numpy.core", "numpy._core")
    for module, name in (
        (f"{core}.multiarray", "_reconstruct"),
        (f"{core}.multiarray", "scalar"),
        (f"{core}.numeric", "_frombuffer"),
    )
} | {("numpy", "ndarray"), ("numpy", "dtype"), ("_codecs", "encode")}  # encode: bytes in a protocol-2 pickle


class _NumpyOnlyUnpickler(pickle.Unpickler):
    def __init__(self, file, path: str, extra: dict[tuple[str, str], type]):
        super().__init__(file, encoding="latin1")  # latin1: Python 2 pickles of numpy arrays (MANO's files)
        self._path, self._extra = path, extra

    def find_class(self, module: str, name: str):
        if (module, name) in _NUMPY_GLOBALS:
            return super().find_class(module, name)
        if (module, name) in self._extra:
            return self._extra[(module, name)]
        raise InputError(
            f"{self._path}: the pickle refers to {module}.{name}, which is not admitted (only numpy arrays, "
            "dicts, lists, strings and numbers are loaded from a pickle)"
        )


def load_pickle(path: str | Path, extra: dict[tuple[str, str], type] | None = None):
    """The object pickled in the file at ``path``; ``extra`` maps further (module, name) to stand-in classes."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except OSError as err:
        raise InputError(f"{path}: not readable ({err})") from None
    return _unpickle(str(path), data, extra or {})


def load_pickled_npy(path: str | Path):
    """The object in a ``.npy`` file that ``np.save`` wrote from a Python object (a dict, say); the header is
    parsed by numpy, the payload by the restricted unpickler."""
    try:
        with open(path, "rb") as f:
            version = np.lib.format.read_magic(f)
            read_header = (
                np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            )
            shape, _, dtype = read_header(f)
            payload = f.read()
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except (OSError, ValueError) as err:
        raise InputError(f"{path}: not a readable .npy file ({err})") from None
    if dtype != np.dtype(object) or shape != ():
        raise InputError(f"{path}: expected one pickled object (a dict), got a {dtype} array of shape {shape}")
    return _unpickle(str(path), payload, {})


def _unpickle(path: str, data: bytes, extra: dict):
    try:
        value = _NumpyOnlyUnpickler(io.BytesIO(data), path, extra).load()
    except InputError:
        raise
    except Exception as err:  # a corrupt or truncated pickle: any of pickle's many error types
        raise InputError(f"{path}: not a readable pickle ({type(err).__name__}: {err})") from None
    return value.item() if isinstance(value, np.ndarray) and value.dtype == object and value.shape == () else value
