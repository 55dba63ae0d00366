"""The advdex-train command line: the documented pipe through the console scripts, bad input (exit 2, one line),
recipes, features and the t-SNE figure."""

import json
import shutil

import numpy as np
import pytest
import zarr
from tests.advdex_train.conftest import make_store, tiny_args
from tests.conftest import invoke

from advdex_policy import load_checkpoint
from advdex_train.cli import main

needs_exe = pytest.mark.skipif(shutil.which("advdex-train") is None, reason="console scripts not installed")


@needs_exe
def test_jaas_map_pipe_trains_with_the_default_recipe(piped_run):
    path = piped_run.root / piped_run.checkpoint
    assert piped_run.checkpoint.startswith("runs/ours-")
    model = load_checkpoint(path)
    assert model.domains == ["human", "(unused)"]  # one domain: a second, never-drawn discriminator class
    config = json.loads((path / "config.json").read_text())
    assert config["recipe"]["name"] == "ours" and config["step"] == 5 and config["train"]["augment"] is True
    manifest = json.loads((path / "MANIFEST.json").read_text())["files"]
    assert {"training_state/optimizer.safetensors", "training_state/state.json", "metrics.jsonl"} <= set(manifest)


@pytest.fixture(scope="module")
def bad(tmp_path_factory, stores, trained) -> dict:
    """Names for the bad-input cases: a JAAS v2 store, a store without images, a checkpoint, the stores."""
    root = tmp_path_factory.mktemp("bad")
    v2 = make_store(root / "v2.zarr", "gripper")
    zarr.open_group(v2, mode="r+").attrs["jaas_version"] = 2
    noimg = make_store(root / "noimg.zarr", "gripper")
    shutil.rmtree(f"{noimg}/data/image")
    return {"v2": v2, "noimg": noimg, "ckpt": trained, "tmp": root, **stores}


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["{gripper}", "--recipe", "nope"], "unknown recipe 'nope'"),
        (["--mix", "{human_glove}:abc"], "the weight must be a positive number"),
        (["--mix", "{human_glove}:-1"], "the weight must be a positive number"),
        (["--mix", "{human_glove}"], "expected STORE:WEIGHT"),
        (["{tmp}/missing.zarr"], "missing.zarr: no such store"),
        (["{gripper}", "{v2}"], "jaas_version is 2, expected 1"),
        (["{noimg}"], "no data/image"),
        (["{gripper}", "--recipe", "no-pretrain", "--init", "{ckpt}"], "takes no --init"),
        (["{gripper}", "--recipe", "vitra-style", "--init", "{ckpt}"], "differs from this run's: action_head is 'dit'"),
        (["{gripper}", "--set", "policy.vit_dim"], "expected policy.KEY=VALUE"),
        (["{gripper}", "--set", "policy.widthh=3"], "unknown policy setting 'widthh'"),
        (["{gripper}", "--set", "train.lr=-1"], "train.lr must be a finite number >= 0"),
        (["{gripper}", "--stage", "midtrain"], "midtrain"),
        (["{gripper}", "--batch", "0"], "train.batch must be a positive integer"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(bad, tmp_path, args, expected):
    args = tiny_args(out=tmp_path / "out", extra=[a.format(**bad) for a in args])
    code, out, err = invoke(main, *args)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1 and expected in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--resume", "{ckpt}", "--lr", "1"], "--lr cannot be given"),
        (["--resume", "{ckpt}", "{gripper}"], "STORE cannot be given"),
        (["--resume", "{ckpt}", "--steps", "3"], "--steps must exceed it"),
        (["--resume", "{tmp}"], "not a training checkpoint"),
    ],
)
def test_bad_resume(bad, args, expected):
    code, out, err = invoke(main, *[a.format(**bad) for a in args])
    assert code == 2 and err.startswith("error: ") and expected in err, err


def test_existing_out_needs_overwrite(stores, trained):
    code, _, err = invoke(main, *tiny_args(stores["gripper"], out=trained))
    assert code == 2 and "exists; pass --overwrite" in err


def test_recipes():
    code, out, err = invoke(main, "recipes")
    assert code == 0 and out.split() == ["ours", "no-adv", "no-omnishare", "no-pretrain", "vitra-style", "pi05-style"]
    assert "vitra-style" in err and "GRL" in err
    assert tuple(invoke(main, "recipes", "--quiet")) == (0, out, "")
    code, out, _ = invoke(main, "recipes", "--json")
    recipes = {r["name"]: r for r in json.loads(out)}
    assert recipes["vitra-style"]["domains"] == ["human_video"]
    assert recipes["pi05-style"]["policy"]["objective"] == "flow"
    assert recipes["no-adv"]["train"]["adv_weight"] == 0 and recipes["no-omnishare"]["exclude"] == ["human_glove"]


@pytest.mark.parametrize(("threads", "omp"), [(1, "2"), (2, "1")])
def test_threads_set_torchs_thread_count_for_the_training_steps(monkeypatch, stores, tmp_path, threads, omp):
    import torch

    from advdex_train.loop import Trainer

    seen, step = [], Trainer._train_step

    def counting_step(self, *args):
        seen.append(torch.get_num_threads())
        return step(self, *args)

    monkeypatch.setattr(Trainer, "_train_step", counting_step)
    monkeypatch.setenv("OMP_NUM_THREADS", omp)  # --threads wins over it
    before = torch.get_num_threads()
    args = tiny_args(stores["gripper"], steps=2, out=tmp_path / "t", extra=["--threads", str(threads)])
    code, _, err = invoke(main, *[a for a in args if a != "--quiet"])
    assert code == 0, err
    assert seen == [threads, threads] and f", {threads} threads, from step 0" in err
    assert torch.get_num_threads() == before  # the caller's own count comes back
    assert json.loads((tmp_path / "t" / "config.json").read_text())["train"]["threads"] == threads


def test_bad_threads_are_one_line_and_exit_2(stores, tmp_path):
    code, _, err = invoke(main, *tiny_args(stores["gripper"], out=tmp_path / "t", extra=["--threads", "0"]))
    assert code == 2 and err.strip() == "error: --threads must be a positive integer, got 0"


def test_vitra_style_pretrains_on_human_video_only(stores, tmp_path):
    args = tiny_args(
        stores["human_video"], stores["gripper"], steps=2, out=tmp_path / "v", extra=["--recipe", "vitra-style"]
    )
    code, out, err = invoke(main, *args)
    assert code == 0, err
    model = load_checkpoint(tmp_path / "v")
    assert model.config.action_head == "causal" and model.config.cfg_scale > 1
    assert "human_video" in model.domains and "gripper" not in model.domains
    config = json.loads((tmp_path / "v" / "config.json").read_text())
    assert [m["url"] for m in config["mixture"]] == [stores["human_video"]]


def test_posttrain_from_init(stores, trained, tmp_path):
    args = tiny_args(
        stores["dexh13"],
        stores["human_glove"],
        steps=2,
        out=tmp_path / "post",
        extra=["--stage", "posttrain", "--init", trained],
    )
    code, out, err = invoke(main, *args)
    assert code == 0, err
    model, source = load_checkpoint(tmp_path / "post"), load_checkpoint(trained)
    assert model.domains == ["dexh13", "human_glove"]
    assert json.loads((tmp_path / "post" / "config.json").read_text())["init"] == trained
    assert model.config.vit_dim == source.config.vit_dim


def test_features_and_tsne(stores, trained, tmp_path):
    code, out, err = invoke(
        main,
        "features",
        "--ckpt",
        trained,
        stores["human_glove"],
        stores["gripper"],
        stores["dexh13"],
        "--out",
        tmp_path / "f.npz",
        "--per-store",
        "20",
        "--device",
        "cpu",
    )
    assert code == 0, err
    assert out.strip() == str(tmp_path / "f.npz")
    with np.load(tmp_path / "f.npz", allow_pickle=False) as f:
        assert f["z"].shape == (60, 32) and list(f["domain_names"]) == ["dexh13", "gripper", "human_glove"]
        assert sorted(np.bincount(f["domain"])) == [20, 20, 20]
    code, out, err = invoke(main, "tsne", tmp_path / "f.npz", "--out", tmp_path / "t.png")
    assert code == 0, err
    assert out.strip() == str(tmp_path / "t.png") and (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    assert "silhouette" in err and "held-out probe balanced accuracy" in err
    quiet = invoke(main, "tsne", tmp_path / "f.npz", "--out", tmp_path / "t.png", "--overwrite", "--quiet")
    assert tuple(quiet) == (0, out, "")
    code, out, _ = invoke(main, "tsne", tmp_path / "f.npz", "--out", tmp_path / "t.png", "--overwrite", "--json")
    summary = json.loads(out)
    assert -1 <= summary["silhouette"] <= 1 and summary["points"] == 60
    assert summary["probe_balanced_accuracy"] > summary["probe_chance"]  # tinted images: domains are visible
    code, _, err = invoke(main, "tsne", tmp_path / "t.png", "--out", tmp_path / "u.png")
    assert code == 2 and "t.png: not a readable .npz file" in err
