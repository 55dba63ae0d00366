"""Files that are not what their name says, and millimetres: exit 2 with one line naming the path (in process)."""

from __future__ import annotations

import numpy as np
import pytest
from tests.conftest import invoke

from jaas_map.cli import main
from jaas_map.examples import example_episode


@pytest.fixture
def mano(tmp_path):
    episode = example_episode("mano", seed=0, frames=12, image_size=16)
    return episode


def convert(tmp_path, path, *args):
    result = invoke(main, "--from", "mano", path, "--out", tmp_path / "out.zarr", "--quiet", *args)
    assert not (tmp_path / "out.zarr").exists() or result.code == 0
    return result


def test_text_file_named_npz(tmp_path):
    (tmp_path / "x.npz").write_text("transl,global_orient\n1,2\n")
    result = convert(tmp_path, tmp_path / "x.npz")
    assert result.one_line_error and f"{tmp_path / 'x.npz'}: not a readable .npz file" in result.stderr


def test_truncated_npz(tmp_path, mano):
    np.savez(tmp_path / "x.npz", **mano)
    data = (tmp_path / "x.npz").read_bytes()
    (tmp_path / "x.npz").write_bytes(data[: len(data) // 2])
    result = convert(tmp_path, tmp_path / "x.npz")
    assert result.one_line_error and str(tmp_path / "x.npz") in result.stderr


def test_npy_named_npz(tmp_path):
    with open(tmp_path / "x.npz", "wb") as f:
        np.save(f, np.zeros(3))
    result = convert(tmp_path, tmp_path / "x.npz")
    assert result.one_line_error and "holds one .npy array, expected a .npz archive" in result.stderr


def test_zero_d_global_orient(tmp_path, mano):
    np.savez(tmp_path / "x.npz", **mano | {"global_orient": np.float64(0.1)})
    result = convert(tmp_path, tmp_path / "x.npz")
    assert result.one_line_error and "'global_orient' is a single value (shape ())" in result.stderr


def test_strings_for_numbers(tmp_path, mano):
    np.savez(tmp_path / "x.npz", **mano | {"transl": np.full((12, 3), "1.0")})
    result = convert(tmp_path, tmp_path / "x.npz")
    assert result.one_line_error and "'transl' must be numeric, got dtype <U3" in result.stderr


def test_millimetres_are_refused_with_the_scale_hint(tmp_path, mano):
    np.savez(tmp_path / "x.npz", **mano | {"transl": mano["transl"] * 1000 + 400})
    result = convert(tmp_path, tmp_path / "x.npz")
    assert result.one_line_error and "right wrist position is" in result.stderr
    assert "m from the origin at frame 0" in result.stderr and "pass --scale 0.001" in result.stderr


def test_scale_converts_millimetres(tmp_path, mano):
    from advdex_common.store import open_store

    np.savez(tmp_path / "m.npz", **mano)
    np.savez(tmp_path / "mm.npz", **mano | {"transl": mano["transl"] * 1000})
    assert convert(tmp_path, tmp_path / "m.npz").code == 0
    metres = open_store(str(tmp_path / "out.zarr")).load("jaas")
    result = invoke(main, "--from", "mano", tmp_path / "mm.npz", "--out", tmp_path / "mm.zarr", "--scale", "0.001")
    assert result.code == 0, result.stderr
    np.testing.assert_allclose(open_store(str(tmp_path / "mm.zarr")).load("jaas"), metres, atol=1e-5)


def test_scale_converts_a_wrist_joint_the_file_gives_but_not_the_template_s(tmp_path, mano):
    from advdex_common.skeleton import j0 as template_j0
    from advdex_common.store import open_store

    given = template_j0("right") + 0.004  # a subject's J0, not the template's
    np.savez(tmp_path / "m.npz", **mano | {"j0": given})
    np.savez(tmp_path / "mm.npz", **mano | {"transl": mano["transl"] * 1000, "j0": given * 1000})
    np.savez(tmp_path / "mm-template.npz", **mano | {"transl": mano["transl"] * 1000})
    np.savez(tmp_path / "m-template.npz", **mano)
    for name in ("m", "mm", "mm-template", "m-template"):
        scale = ["--scale", "0.001"] if name.startswith("mm") else []
        result = invoke(main, "--from", "mano", tmp_path / f"{name}.npz", "--out", tmp_path / f"{name}.zarr", *scale)
        assert result.code == 0, result.stderr
    load = lambda name: open_store(str(tmp_path / f"{name}.zarr")).load("jaas")  # noqa: E731
    np.testing.assert_allclose(load("mm"), load("m"), atol=1e-5)
    np.testing.assert_allclose(load("mm-template"), load("m-template"), atol=1e-5)


def test_object_points_in_millimetres(tmp_path, mano):
    np.savez(tmp_path / "x.npz", **mano | {"object_points": np.full((4, 3), 3000.0)})
    result = convert(tmp_path, tmp_path / "x.npz")
    assert result.one_line_error and "object_points is 5196.2 m from the origin at point 0" in result.stderr


@pytest.mark.parametrize("scale", ["0", "-1", "nan"])
def test_scale_must_be_positive(tmp_path, mano, scale):
    np.savez(tmp_path / "x.npz", **mano)
    result = convert(tmp_path, tmp_path / "x.npz", "--scale", scale)
    assert result.one_line_error and "--scale must be a positive number" in result.stderr
