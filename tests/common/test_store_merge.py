"""merge_stores: concatenation, recomputed stats, mixed embodiments and refusals."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import zarr

from advdex_common.errors import InputError
from advdex_common.store import Episode, masked_stats, merge_stores, open_store, write_store


def episodes(rng, lengths, d, image=True, tactile=False):
    return [
        Episode(
            jaas=(rng.standard_normal((n, 108)) + rng.uniform(-5, 5)).astype(np.float32),
            jaas_mask=rng.random((n, 108)) < 0.5,
            native=rng.standard_normal((n, d)).astype(np.float32),
            domain=f"dom{d}",
            task="pick",
            instruction=f"pick {i}",
            image=rng.integers(0, 256, (n, 4, 4, 3), dtype=np.uint8) if image else None,
            tactile=np.ones((n, 2), np.float32) if tactile else None,
        )
        for i, n in enumerate(lengths)
    ]


def test_merge_concatenates_and_recomputes_stats(tmp_path):
    rng = np.random.default_rng(0)
    a, b = episodes(rng, [4, 9], 19), episodes(rng, [30], 19)
    url_a = write_store(str(tmp_path / "a.zarr"), a, embodiment="dexh13", fps=10)
    url_b = write_store(str(tmp_path / "b.zarr.zip"), b, embodiment="dexh13", fps=10)
    out = merge_stores([url_a, url_b], str(tmp_path / "c.zarr"), provenance={"version": "9.9"})
    merged = open_store(out)
    assert (merged.n_episodes, merged.n_frames, merged.embodiment) == (3, 43, "dexh13")
    for e, episode in enumerate(a + b):
        got = merged.episode(e)
        np.testing.assert_array_equal(got.jaas, episode.jaas)
        np.testing.assert_array_equal(got.image, episode.image)
        assert got.instruction == episode.instruction
    jaas = np.concatenate([e.jaas for e in a + b])
    mask = np.concatenate([e.jaas_mask for e in a + b])
    assert merged.stats == json.loads(json.dumps(masked_stats(jaas, mask)))
    assert merged.stats != open_store(url_a).stats
    provenance = merged.attrs["provenance"]
    assert provenance["inputs"] == [url_a, url_b] and provenance["version"] == "9.9"
    with pytest.raises(InputError, match="exists; pass --overwrite"):
        merge_stores([url_a], out)
    assert open_store(merge_stores([url_a], out, overwrite=True)).n_episodes == 2


def test_merge_of_two_embodiments_is_mixed(tmp_path):
    rng = np.random.default_rng(1)
    a, b = episodes(rng, [3], 19), episodes(rng, [5, 2], 102)
    url_a = write_store(str(tmp_path / "a.zarr"), a, embodiment="dexh13", fps=10)
    url_b = write_store(str(tmp_path / "b.zarr"), b, embodiment="mano", fps=10)
    merged = open_store(merge_stores([url_a, url_b], str(tmp_path / "c.zarr")))
    assert merged.embodiment == "mixed" and merged.attrs["native_dims"] == {"dexh13": 19, "mano": 102}
    assert merged.episode_embodiments == ["dexh13", "mano", "mano"]
    assert merged.arrays.native.shape == (10, 102)
    for e, episode in enumerate(a + b):
        np.testing.assert_array_equal(merged.episode(e).native, episode.native)
    again = open_store(merge_stores([merged.url, url_a], str(tmp_path / "d.zarr")))
    assert again.episode_embodiments == ["dexh13", "mano", "mano", "dexh13"]


@pytest.mark.parametrize(
    ("second", "message"),
    [
        (dict(fps=20), r"has fps=20.0 but .* has 10.0"),
        (dict(frame="camera"), r"has frame='camera' but"),
        (dict(image=False), r"a.zarr has images but .*b.zarr lacks it"),
        (dict(tactile=True), r"b.zarr has tactile but .*a.zarr lacks it"),
    ],
)
def test_merge_refuses_incompatible_stores(tmp_path, second, message):
    rng = np.random.default_rng(2)
    url_a = write_store(str(tmp_path / "a.zarr"), episodes(rng, [3], 19), embodiment="dexh13", fps=10)
    kwargs = {"fps": second.get("fps", 10), "frame": second.get("frame", "world")}
    data = episodes(rng, [3], 19, image=second.get("image", True), tactile=second.get("tactile", False))
    url_b = write_store(str(tmp_path / "b.zarr"), data, embodiment="dexh13", **kwargs)
    with pytest.raises(InputError, match=message):
        merge_stores([url_a, url_b], str(tmp_path / "c.zarr"))
    assert not os.path.exists(tmp_path / "c.zarr")


def test_merge_drops_partial_arrays_when_asked(tmp_path):
    rng = np.random.default_rng(4)
    url_a = write_store(str(tmp_path / "a.zarr"), episodes(rng, [3], 19, tactile=True), embodiment="dexh13", fps=10)
    url_b = write_store(str(tmp_path / "b.zarr"), episodes(rng, [2], 19, image=False), embodiment="dexh13", fps=10)
    merged = open_store(merge_stores([url_a, url_b], str(tmp_path / "c.zarr"), drop_partial=True))
    assert merged.n_frames == 5 and not merged.has_tactile and not merged.has_images


def test_merge_refuses_another_jaas_version(tmp_path):
    rng = np.random.default_rng(3)
    url_a = write_store(str(tmp_path / "a.zarr"), episodes(rng, [3], 19), embodiment="dexh13", fps=10)
    url_b = write_store(str(tmp_path / "b.zarr"), episodes(rng, [3], 19), embodiment="dexh13", fps=10)
    zarr.open_group(url_b, mode="r+").attrs["jaas_version"] = 2
    with pytest.raises(InputError, match="jaas_version is 2, expected 1"):
        merge_stores([url_a, url_b], str(tmp_path / "c.zarr"))
    assert not os.path.exists(tmp_path / "c.zarr")
