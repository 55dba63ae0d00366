"""Fuzz: corrupt a JAAS store, a prediction store and an input .npz (flip a byte, truncate, delete a chunk, write
NaN, swap a dtype) and run the tools on it in process. Every run must exit 0 with the intact result, or exit 2
with one ``error:`` line; a traceback, another exit code, or a different result from exit 0 fails.

``make test`` runs a few examples of each (well under a minute); ``make fuzz`` (``-m fuzz``, FUZZ_EXAMPLES) runs
many more."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr
from hypothesis import assume
from hypothesis import strategies as st
from tests.common.test_store_integrity import small_store
from tests.conftest import invoke
from tests.fuzz_contract import check, quick_and_long
from tests.hand_metrics.conftest import store_arrays

from advdex_common.predictions import write_predictions
from hand_metrics.cli import main as hand_metrics
from jaas_map.cli import main as jaas_map
from jaas_map.examples import example_episode

CORRUPTIONS = ("flip", "truncate", "delete", "nan", "dtype")
# a dtype swap keeps the values (float64: read as before) or makes them unreadable as numbers (strings)
SWAPPED_DTYPES = (np.float64, np.str_)


def _files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file() and p.name != "zarr.json")


def corrupt_npz(path: Path, how: str, pick: int, byte: int) -> None:
    """Damage an .npz file: its bytes for flip / truncate / delete (truncated to nothing or to a prefix), its
    float arrays rewritten for nan (one value) and dtype (one array, SWAPPED_DTYPES)."""
    if how in ("nan", "dtype"):
        arrays = dict(np.load(path, allow_pickle=False))
        floats = sorted(k for k, v in arrays.items() if v.dtype.kind == "f" and v.size)
        name = floats[pick % len(floats)]
        if how == "nan":
            arrays[name] = arrays[name].copy()
            arrays[name].reshape(-1)[byte % arrays[name].size] = np.nan
        else:
            arrays[name] = arrays[name].astype(SWAPPED_DTYPES[byte % len(SWAPPED_DTYPES)])
        np.savez(path, **arrays)
        return
    data = bytearray(path.read_bytes())
    if how == "flip":
        data[byte % len(data)] ^= 0xFF
    else:
        data = data[: byte % len(data)] if how == "truncate" else b""
    path.write_bytes(bytes(data))


def corrupt(root: Path, how: str, pick: int, byte: int) -> None:
    """Damage the store or file at ``root``: chunk files for flip / truncate / delete, arrays for nan / dtype."""
    if root.is_file():
        corrupt_npz(root, how, pick, byte)
        return
    if how in ("flip", "truncate", "delete"):
        chunk = _files(root)[pick % len(_files(root))]
        data = chunk.read_bytes()
        if how == "flip":
            flipped = bytearray(data)
            flipped[byte % len(data)] ^= 0xFF
            chunk.write_bytes(bytes(flipped))
        elif how == "truncate":
            chunk.write_bytes(data[: byte % len(data)])
        else:
            chunk.unlink()
        return
    group = zarr.open_group(str(root), mode="a")
    floats = [f"{g}/{n}" for g in ("data", "meta") if g in group for n, a in group[g].arrays() if a.dtype.kind == "f"]
    name = floats[pick % len(floats)]
    values = group[name][:]
    if how == "nan":
        values.reshape(-1)[byte % values.size] = np.nan
        group[name][:] = values
    else:  # the array rewritten as float64: a dtype no reader expects for it
        attrs = dict(group[name].attrs)
        del group[name]
        group.create_array(name, data=values.astype(np.float64), attributes=attrs)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("pristine")
    npz = root / "mano.npz"
    np.savez(npz, **example_episode("mano", seed=0, frames=6, image_size=8))
    return {
        "store": Path(small_store(root / "s.zarr")),
        "predictions": Path(write_predictions(root / "p.zarr", **store_arrays(m=4, h=2))),
        "npz": npz,
    }


def _copy(source: Path, where: Path) -> Path:
    target = where / source.name
    if target.exists():
        shutil.rmtree(target) if target.is_dir() else target.unlink()
    (shutil.copytree if source.is_dir() else shutil.copyfile)(source, target)
    return target


def run_tool(kind: str, path: Path, out: Path):
    if kind == "store":
        return invoke(jaas_map, "inspect", "--json", path)
    if kind == "predictions":
        return invoke(hand_metrics, path, "--bootstrap", "0", "--json", "--quiet")
    shutil.rmtree(out, ignore_errors=True)
    result = invoke(jaas_map, "--from", "mano", path, "--out", out, "--quiet")
    if result.code == 0:  # the converted store's content is the result
        result.stdout = json.dumps(np.asarray(zarr.open_group(str(out))["data/jaas"][:]).round(5).tolist())
    return result


def fuzz(pristine, tmp_path_factory, kind, how, pick, byte):
    # NaN means something in a prediction store (a diverged model: exit 3; a state without the hand), so a
    # NaN written there may change the result with exit 0 by design
    assume(not (kind == "predictions" and how == "nan"))
    where = tmp_path_factory.mktemp("case", numbered=True)
    intact = run_tool(kind, _copy(pristine[kind], where), where / "out.zarr")
    assert intact.code == 0, intact.stderr
    path = _copy(pristine[kind], where)
    corrupt(path, how, pick, byte)
    check(run_tool(kind, path, where / "out.zarr"), intact.stdout)
    if kind == "store":  # validate decodes every chunk: exit 0 only if nothing changed
        result = invoke(jaas_map, "validate", path)
        assert "Traceback" not in result.stderr and (result.code == 0 or result.one_line_error), result.stderr


CASE = dict(
    kind=st.sampled_from(("store", "predictions", "npz")),
    how=st.sampled_from(CORRUPTIONS),
    pick=st.integers(0, 1000),
    byte=st.integers(0, 1 << 20),
)


test_fuzz_quick, test_fuzz_long = quick_and_long(fuzz, **CASE)
