"""Fuzz: corrupt a JAAS store, a prediction store and an input .npz (flip a byte, truncate, delete a chunk, write
NaN, swap a dtype) and run the tools on it in process. Every run must exit 0 with the intact result, or exit 2
with one ``error:`` line; a traceback, another exit code, or a different result from exit 0 fails.

``make test`` runs a few examples of each (well under a minute); ``make fuzz`` (``-m fuzz``, FUZZ_EXAMPLES) runs
many more."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st
from tests.common.test_store_integrity import small_store
from tests.hand_metrics.conftest import store_arrays
from tests.in_process import invoke

from advdex_common.predictions import write_predictions
from hand_metrics.cli import main as hand_metrics
from jaas_map.cli import main as jaas_map
from jaas_map.examples import example_episode

QUICK = 8
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", 300))
CORRUPTIONS = ("flip", "truncate", "delete", "nan", "dtype")


def _files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file() and p.name != "zarr.json")


def corrupt(root: Path, how: str, pick: int, byte: int) -> None:
    """Damage the store or file at ``root``: chunk files for flip / truncate / delete, arrays for nan / dtype."""
    if root.is_file():
        data = bytearray(root.read_bytes())
        if how in ("flip", "nan", "dtype"):
            data[byte % len(data)] ^= 0xFF
        elif how in ("truncate", "delete"):
            data = data[: byte % len(data)]
        root.write_bytes(bytes(data))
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


def check(result, intact_stdout: str) -> None:
    assert "Traceback" not in result.stderr, result.stderr
    if result.code == 3:  # hand-metrics' documented exit for NaN predictions (a diverged model), one line
        assert result.stderr.splitlines()[-1].startswith("error: ") and "contain NaN" in result.stderr
    elif result.code == 0:
        assert result.stdout == intact_stdout, "exit 0 with a changed result"
    else:
        assert result.one_line_error, (result.code, result.stderr)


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


CASE = dict(kind=st.sampled_from(("store", "predictions", "npz")), how=st.sampled_from(CORRUPTIONS),
            pick=st.integers(0, 1000), byte=st.integers(0, 1 << 20))  # fmt: skip
COMMON = dict(
    deadline=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
    database=None,
    phases=(Phase.explicit, Phase.generate),
)  # no shrinking: a case is a few tool runs


@settings(max_examples=QUICK, **COMMON)
@given(**CASE)
def test_fuzz_quick(pristine, tmp_path_factory, kind, how, pick, byte):
    fuzz(pristine, tmp_path_factory, kind, how, pick, byte)


@pytest.mark.fuzz
@settings(max_examples=EXAMPLES, **COMMON)
@given(**CASE)
def test_fuzz_long(pristine, tmp_path_factory, kind, how, pick, byte):
    fuzz(pristine, tmp_path_factory, kind, how, pick, byte)
