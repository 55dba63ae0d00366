"""The user's own MANO model files (``--mano-model DIR``): the subject's wrist joint J0 from their betas.

The toolkit ships no MANO model (its licence forbids that); a user who has one points ``--mano-model`` at the
folder holding ``MANO_RIGHT.pkl`` (and optionally ``MANO_LEFT.pkl``) as downloaded, or smplx's ``.npz`` versions.
Only the shape part is used: J0(betas) = J_regressor[0] @ (v_template + shapedirs @ betas). Without a left file
the left J0 is the right one mirrored (x negated), as MANO's left model is the right one mirrored.

The official ``.pkl`` files are Python 2 pickles holding chumpy arrays and a scipy sparse regressor; they are
read with the restricted unpickler, chumpy and scipy classes replaced by stand-ins that keep only their arrays,
so neither package is needed and nothing in the file runs.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from advdex_common.errors import InputError
from advdex_common.skeleton import MIRROR
from jaas_map.readers.safe_pickle import load_pickle

MODEL_STEMS = {"right": "MANO_RIGHT", "left": "MANO_LEFT"}
MODEL_KEYS = ("v_template", "shapedirs", "J_regressor")


class _PickledState:
    """Stands in for a class in a model pickle: keeps the state the pickle gives it, runs nothing."""

    def __setstate__(self, state):
        self.state = state if isinstance(state, dict) else {"state": state}


class _ChumpyArray(_PickledState):
    """A chumpy ``Ch``: its value is the array in its state's ``x``."""


class _SparseMatrix(_PickledState):
    """A scipy sparse matrix, rebuilt dense from data, indices and indptr; compressed by column (csc)."""

    by_row = False


class _SparseRowMatrix(_SparseMatrix):
    """The same, compressed by row (csr)."""

    by_row = True


def _reconstructor(cls, base, state):
    """copyreg._reconstructor, for stand-in classes only (Python 2 protocol 0/1 pickles build objects so)."""
    if not (isinstance(cls, type) and issubclass(cls, _PickledState)):
        raise InputError(f"MANO model pickle: refuses to rebuild {cls!r}")
    return cls.__new__(cls)


_STAND_INS = {
    **{(module, "Ch"): _ChumpyArray for module in ("chumpy.ch", "chumpy")},
    **{
        (f"scipy.sparse.{prefix}{fmt}", f"{fmt}_matrix"): cls
        for prefix in ("", "_")
        for fmt, cls in (("csc", _SparseMatrix), ("csr", _SparseRowMatrix))
    },
    ("copy_reg", "_reconstructor"): _reconstructor,
    ("copyreg", "_reconstructor"): _reconstructor,
    ("__builtin__", "object"): object,
    ("builtins", "object"): object,
}


def _as_array(path: Path, key: str, value) -> np.ndarray:
    if isinstance(value, _ChumpyArray) and "x" in value.state:
        return _as_array(path, key, value.state["x"])
    if isinstance(value, _SparseMatrix):
        return _dense(path, key, value.state, value.by_row)
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value.astype(np.float64)
    raise InputError(f"{path}: {key!r} is a {type(value).__name__}, expected a numeric array")


def _dense(path: Path, key: str, state: dict, by_row: bool) -> np.ndarray:
    try:
        shape = tuple(state.get("_shape", state.get("shape")))
        data, indices, indptr = (np.asarray(state[k]) for k in ("data", "indices", "indptr"))
    except (KeyError, TypeError):
        raise InputError(f"{path}: {key!r} is a sparse matrix without data/indices/indptr/shape") from None
    dense = np.zeros(shape if by_row else shape[::-1])  # one row per compressed row (csr) or column (csc)
    for k in range(len(dense)):
        dense[k, indices[indptr[k] : indptr[k + 1]]] = data[indptr[k] : indptr[k + 1]]
    return dense if by_row else dense.T


@dataclass(frozen=True)
class ManoShapeModel:
    """The shape space of one side's MANO model: template vertices, shape directions, joint regressor."""

    v_template: np.ndarray  # (V, 3)
    shapedirs: np.ndarray  # (V, 3, B)
    j_regressor: np.ndarray  # (16, V) dense

    def wrist_joint(self, betas: np.ndarray) -> np.ndarray:
        """(3,) J0 of the subject with shape ``betas`` (the model's own count is used; missing ones are 0)."""
        n = min(len(betas), self.shapedirs.shape[-1])
        vertices = self.v_template + self.shapedirs[..., :n] @ betas[:n]
        return self.j_regressor[0] @ vertices


def _load_side(path: Path) -> ManoShapeModel:
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as data:
            raw = {key: data[key] for key in data.files}
    else:
        raw = load_pickle(path, _STAND_INS)
    if not isinstance(raw, dict) or any(key not in raw for key in MODEL_KEYS):
        found = ", ".join(sorted(raw)) if isinstance(raw, dict) else type(raw).__name__
        raise InputError(f"{path}: a MANO model needs {', '.join(MODEL_KEYS)}; found {found}")
    template, dirs, regressor = (_as_array(path, key, raw[key]) for key in MODEL_KEYS)
    vertices = len(template)
    if template.shape != (vertices, 3) or dirs.shape[:2] != (vertices, 3) or dirs.ndim != 3:
        raise InputError(f"{path}: v_template {template.shape} and shapedirs {dirs.shape} do not match (V, 3, B)")
    if regressor.ndim != 2 or regressor.shape[1] != vertices:
        raise InputError(f"{path}: J_regressor has shape {regressor.shape}, expected (16, {vertices})")
    return ManoShapeModel(template, dirs, regressor)


def _model_file(directory: Path, side: str) -> Path | None:
    return next((p for ext in (".pkl", ".npz") if (p := directory / f"{MODEL_STEMS[side]}{ext}").is_file()), None)


@functools.cache
def load_mano_models(directory: str) -> dict[str, ManoShapeModel]:
    """{side: model} from ``directory``; a right model is required, the left one optional (mirrored then)."""
    root = Path(directory)
    if not root.is_dir():
        raise InputError(f"{directory}: --mano-model must be a directory holding MANO_RIGHT.pkl (or .npz)")
    right = _model_file(root, "right")
    if right is None:
        raise InputError(f"{directory}: no MANO_RIGHT.pkl or MANO_RIGHT.npz (the model files from mano.is.tue.mpg.de)")
    left = _model_file(root, "left")
    return {"right": _load_side(right), **({"left": _load_side(left)} if left else {})}


def subject_wrist_joint(directory: str, side: str, betas: np.ndarray) -> np.ndarray:
    """(3,) J0 in the model frame of ``side`` for shape ``betas``, from the user's MANO files."""
    models = load_mano_models(directory)
    if side in models:
        return models[side].wrist_joint(betas)
    return models["right"].wrist_joint(betas) @ MIRROR
