"""The parts: mixture parsing and sampling, domain weights, stats, augmentation, schedule, EMA, the probe."""

import json
import math

import numpy as np
import pytest
import torch
from tests.advdex_train.conftest import make_store, tiny_args
from tests.conftest import invoke

from advdex_common import threads
from advdex_common.errors import InputError
from advdex_train import distributed
from advdex_train.cli import main
from advdex_train.config import MixtureEntry, TrainConfig, parse_sets
from advdex_train.data import draw, prepare
from advdex_train.diagnostics import episode_interval, linear_probe, silhouette
from advdex_train.mixture import UNUSED_DOMAIN, open_mixture
from advdex_train.optim import lr_factor
from advdex_train.recipes import RECIPES, Recipe, get_recipe


def mixture_of(stores, weights, **kw):
    entries = [MixtureEntry(stores[d], w) for d, w in weights.items()]
    options = {"horizon": 4, "val_fraction": 0.3, "seed": 0, "keep_domain": lambda _: True, "needs_images": True}
    return open_mixture(entries, **{**options, **kw})


def test_mix_parsing():
    assert MixtureEntry.parse("s3://bucket/glove.zarr:5") == MixtureEntry("s3://bucket/glove.zarr", 5.0)
    assert MixtureEntry.parse("a.zarr:0.5").weight == 0.5
    for bad in ("a.zarr", "a.zarr:0", "a.zarr:-2", "a.zarr:nan", "a.zarr:inf", ":3", "a.zarr:x"):
        with pytest.raises(InputError, match="positive number"):
            MixtureEntry.parse(bad)
    assert parse_sets(["policy.dit_depth=2", "train.augment=false", "policy.backbone=hf:/m"]) == {
        "policy": {"dit_depth": 2, "backbone": "hf:/m"},
        "train": {"augment": False},
    }
    with pytest.raises(InputError, match="unknown train setting"):
        TrainConfig.from_dict({"stepz": 3})


def test_mixture_samples_stores_by_weight_and_episodes_uniformly(stores):
    mixture = mixture_of(stores, {"human_glove": 5, "human_video": 4, "gripper": 1})
    picks = draw(mixture, 20_000, np.random.default_rng(1))
    counts = {k: len(p) for k, p in picks}
    assert [counts[k] / 20_000 for k in range(3)] == pytest.approx([0.5, 0.4, 0.1], abs=0.015)
    for k, pairs in picks:
        source = mixture.sources[k]
        assert set(pairs[:, 0]) == set(source.train)  # only training episodes
        shares = np.bincount(pairs[:, 0])[source.train] / len(pairs)
        assert shares == pytest.approx(1 / len(source.train), abs=0.03)
        assert (pairs[:, 1] < source.lengths(pairs[:, 0])).all()
    assert not set(mixture.sources[0].val) & set(mixture.sources[0].train)


def test_domain_weights_are_inverse_mixture_frequency(stores):
    mixture = mixture_of(stores, {"human_glove": 5, "human_video": 4, "gripper": 1})
    assert mixture.domains == ["gripper", "human_glove", "human_video"]
    freq = mixture.domain_frequency()
    np.testing.assert_allclose(freq, [0.1, 0.5, 0.4])
    weights = mixture.domain_weights().numpy()
    np.testing.assert_allclose(weights, 1 / (3 * freq), rtol=1e-6)
    assert (freq * weights).sum() == pytest.approx(1)


def test_recipe_domain_filter_and_single_domain(stores):
    keep = get_recipe("no-omnishare").pretrain_filter
    mixture = mixture_of(stores, {"human_glove": 5, "human_video": 4, "gripper": 1}, keep_domain=keep)
    assert mixture.domains == ["gripper", "human_video"] and len(mixture.sources) == 2
    single = mixture_of(stores, {"human_video": 1, "gripper": 1}, keep_domain=get_recipe("vitra-style").pretrain_filter)
    assert single.domains == ["human_video", UNUSED_DOMAIN]
    assert single.domain_weights().tolist() == [1.0, 0.0]
    with pytest.raises(InputError, match="no training episodes"):
        mixture_of(stores, {"gripper": 1}, keep_domain=get_recipe("vitra-style").pretrain_filter)
    for recipe in RECIPES.values():
        assert Recipe.from_dict(recipe.to_dict()) == recipe


def test_stats_cover_only_training_episodes(stores):
    from advdex_common.store import masked_stats

    mixture = mixture_of(stores, {"human_glove": 1, "gripper": 1})
    rows = [(s.store, s.store.episode_slice(int(e))) for s in mixture.sources for e in s.train]
    exact = masked_stats(
        np.concatenate([store.load("jaas")[r] for store, r in rows]),
        np.concatenate([store.load("jaas_mask")[r] for store, r in rows]),
    )
    assert mixture.stats["count"] == exact["count"]
    observed = [j for j, c in enumerate(exact["count"]) if c]
    for key in ("mean", "std", "min", "max"):
        np.testing.assert_allclose(
            [mixture.stats[key][j] for j in observed], [exact[key][j] for j in observed], atol=1e-6, err_msg=key
        )


def test_prepare_resizes_and_augments_deterministically():
    images = torch.from_numpy(np.random.default_rng(0).integers(0, 256, (4, 24, 24, 3), dtype=np.uint8))
    assert prepare(images, 24, None) is images
    out = prepare(images, 48, None)
    assert out.shape == (4, 48, 48, 3) and out.dtype == torch.uint8
    a, b = prepare(images, 48, np.random.default_rng(5)), prepare(images, 48, np.random.default_rng(5))
    assert torch.equal(a, b) and not torch.equal(a, out)
    flat = torch.full((2, 24, 24, 3), 128, dtype=torch.uint8)  # a grey image stays grey under shift + jitter
    jittered = prepare(flat, 24, np.random.default_rng(1)).float()
    assert (jittered.std(dim=(1, 2, 3)) < 1).all()


def test_schedule():
    assert lr_factor(0, 10, 100) == pytest.approx(0.1) and lr_factor(9, 10, 100) == 1.0
    assert lr_factor(55, 10, 100) == pytest.approx(0.5) and lr_factor(100, 10, 100) == pytest.approx(0)
    assert all(lr_factor(k, 10, 100) >= lr_factor(k + 1, 10, 100) for k in range(9, 100))


def test_probe_and_pad():
    rng = np.random.default_rng(0)
    d = np.repeat([0, 1, 2], 100)
    separable = rng.normal(size=(300, 8)) + 8 * np.eye(8)[d]
    result = linear_probe(separable[::2], d[::2], separable[1::2], d[1::2])
    assert result.balanced_accuracy == 1.0 and result.proxy_a_distance == 2.0 and result.chance == pytest.approx(1 / 3)
    noise = rng.normal(size=(300, 8))
    result = linear_probe(noise[::2], d[::2], noise[1::2], d[1::2])
    assert abs(result.proxy_a_distance) < 0.5  # chance: 2 (1 - K/(K-1) err) ~ 0
    assert linear_probe(noise, np.zeros(300, int), noise, d) is None
    assert silhouette(separable, d) > 0.2 and abs(silhouette(noise, d)) < 0.05
    binary = linear_probe(noise[::2], d[::2] % 2, noise[1::2], d[1::2] % 2)
    assert math.isclose(binary.proxy_a_distance, 2 * (1 - 2 * (1 - binary.balanced_accuracy)))  # K = 2: classic


def test_probe_interval_resamples_episodes_not_windows():
    """Each episode's windows are all right or all wrong (as neighbouring frames are): the interval over 8
    episodes is wide and covers chance for a probe that is right on half of them, however many windows each
    has; over 200 such episodes it narrows around the estimate. Fewer than two episodes: no interval."""
    rng = np.random.default_rng(0)

    def episodes(n: int, windows: int = 64):
        truth = np.repeat(np.arange(n) % 2, windows)  # two domains, alternating episodes
        right = np.repeat(rng.permutation(np.arange(n) % 2 == 0), windows)  # half the episodes right
        return truth, np.where(right, truth, 1 - truth), np.repeat(np.arange(n), windows)

    low, high = episode_interval(*episodes(8))
    assert low < 0.5 < high and high - low > 0.4
    low, high = episode_interval(*episodes(200))
    assert low < 0.5 < high and high - low < 0.2
    truth, predicted, _ = episodes(4)
    assert episode_interval(truth, predicted, np.zeros(len(truth), int)) == (None, None)
    noise, d = rng.normal(size=(256, 4)), np.repeat([0, 1], 128)
    result = linear_probe(noise, d, noise, d, groups_test=np.repeat(np.arange(8), 32))
    assert result.n_heldout_episodes == 8 and result.ci_low <= result.balanced_accuracy <= result.ci_high


def test_fsspec_store_url(tmp_path):
    url = make_store("memory://advdex-train-test/g.zarr", "gripper")
    code, out, err = invoke(main, *tiny_args(url, steps=2, out=tmp_path / "m"))
    assert code == 0, err
    assert json.loads((tmp_path / "m" / "config.json").read_text())["mixture"][0]["url"] == url


@pytest.mark.parametrize(
    ("local", "omp", "expected"),
    [
        (None, None, 8),  # one process: all the cores it may use
        ("3", None, 2),  # torchrun, 3 processes on this machine: a third each
        ("3", "1", 2),  # torchrun's own OMP_NUM_THREADS=1 counts as unset
        ("3", "4", 4),
        (None, "1", 1),  # one the user set is honoured
        (None, "4,2", 8),
        (None, "0", 8),
        ("16", None, 1),
    ],  # not a count: unset; at least 1
)
def test_a_training_process_takes_its_share_of_the_cores(monkeypatch, local, omp, expected):
    monkeypatch.setattr(threads, "usable_cores", lambda: 8)
    for name, value in (("LOCAL_WORLD_SIZE", local), ("OMP_NUM_THREADS", omp)):
        if value is None:
            monkeypatch.delenv(name, raising=False)
        else:
            monkeypatch.setenv(name, value)
    assert distributed.threads(None) == expected
    assert distributed.threads(5) == 5  # --threads wins
