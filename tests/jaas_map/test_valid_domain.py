"""The optional per-frame ``valid`` key (a frame without labels: its JAAS mask all False) and the ``domain`` string
(the episode's domain when --domain is not given) of the native .npz formats."""

import numpy as np
import pytest
from tests.conftest import invoke

from advdex_common.store import open_store
from jaas_map.cli import main
from jaas_map.examples import example_episode


def convert(*args) -> None:
    """``jaas-map --from ARGS``, which must succeed."""
    result = invoke(main, "--from", *args)
    assert result.code == 0, result.stderr


@pytest.fixture(autouse=True)
def in_tmp_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the commands name their files relative to it


def test_invalid_frames_are_masked_and_the_files_domain_is_used(tmp_path, mano_episode):
    valid = np.ones(12, bool)
    valid[[3, 4, 9]] = False
    np.savez(tmp_path / "a.npz", **mano_episode, valid=valid, domain="human_video")
    np.savez(tmp_path / "b.npz", **mano_episode, valid=valid.astype(np.uint8))  # 0/1 too; no domain
    convert("mano", "a.npz", "b.npz", "--out", "s.zarr")
    store = open_store(str(tmp_path / "s.zarr"))
    mask = store.load("jaas_mask")
    for rows in (slice(0, 12), slice(12, 24)):
        assert not mask[rows][~valid].any() and mask[rows][valid][:, :54].all()
    assert store.domains == ["human_video", "human"]  # b: the MANO default
    jaas = store.load("jaas")
    assert np.isfinite(jaas).all() and store.stats["count"][0] == 2 * valid.sum()  # stats skip invalid frames
    convert("mano", "a.npz", "--out", "t.zarr", "--domain", "glove_override")
    assert open_store(str(tmp_path / "t.zarr")).domains == ["glove_override"]  # --domain wins


def test_native_formats_read_valid_and_domain_too(tmp_path):
    episode = example_episode("dexh13", seed=0, frames=6, image_size=8)
    valid = np.array([True, True, False, True, True, True])
    np.savez(tmp_path / "d.npz", **episode, valid=valid, domain="dexh13_sim")
    convert("dexh13", "d.npz", "--out", "s.zarr")
    store = open_store(str(tmp_path / "s.zarr"))
    assert store.domains == ["dexh13_sim"] and not store.load("jaas_mask")[2].any()
    assert store.load("jaas_mask")[[0, 1, 3]].any(axis=1).all()


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        ({"valid": np.ones(11, bool)}, "'valid' has shape (11,), expected (12,)"),
        ({"valid": np.full(12, 0.5)}, "'valid' must be bool (or 0/1)"),
        ({"domain": ""}, "'domain' is empty"),
        ({"domain": np.zeros(3)}, "'domain' must be one string"),
    ],
)
def test_bad_valid_or_domain(tmp_path, mano_episode, extra, expected):
    np.savez(tmp_path / "x.npz", **mano_episode, **extra)
    result = invoke(main, "--from", "mano", tmp_path / "x.npz", "--out", tmp_path / "o.zarr")
    assert result.code == 2 and result.stderr.startswith("error: ") and expected in result.stderr
    assert not (tmp_path / "o.zarr").exists()
