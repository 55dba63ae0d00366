"""advdex-eval predict: the documented shell chain (jaas-map | advdex-train, predict | hand-metrics) and trials of
the trained checkpoint; in process: shapes, ground truth padded at an episode's end, object points moved by
their poses, predictions independent of --batch and --every, CheckpointPolicy's reseed / act_batch, and bad
input as one line with exit 2."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess

import numpy as np
import pytest
import torch
import zarr
from tests.advdex_train.conftest import TINY
from tests.conftest import ONE_THREAD, invoke, shell
from tests.policy.conftest import one_thread  # noqa: F401 (autouse: one torch thread in this module)

from advdex_common.jaas import JAAS_DIM
from advdex_common.predictions import open_predictions
from advdex_common.rotations import quat_to_matrix
from advdex_common.store import Episode, open_store, write_store
from advdex_common.store.actions import policy_stats
from advdex_eval.cli import main
from advdex_eval.predict import predict_store, sample_frames, sample_noise
from advdex_policy import AdvDexPolicy, CheckpointPolicy, PolicyConfig, save_checkpoint

needs_exe = pytest.mark.skipif(shutil.which("advdex-eval") is None, reason="console scripts not installed")
H = TINY["horizon"]  # 4
LENGTHS = (6, 3)  # the in-process store's episodes: the second is shorter than the horizon


@pytest.fixture(scope="module")
def chain(piped_run):
    """The checkpoint of ``jaas-map --from mano | advdex-train`` (tests/conftest.py), and its two push_cube trials
    started in the background (they run while the predict test runs)."""
    command = (
        f"advdex-eval trials --policy {piped_run.checkpoint} --tasks push_cube --trials 2 --image-size 32 "
        "--time-limit 1 --out r --quiet"
    )
    trials = subprocess.Popen(
        ["bash", "-c", command],
        cwd=piped_run.root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **ONE_THREAD},
    )
    yield piped_run, trials
    if trials.poll() is None:
        trials.kill()
        trials.communicate()


@needs_exe
def test_predict_pipes_into_hand_metrics(chain):
    run, _ = chain
    root = run.root
    command = f"advdex-eval predict --ckpt {run.checkpoint} x.zarr --every 4 | hand-metrics --json --bootstrap 0"
    result = shell(command, root, check=True, env=ONE_THREAD)
    summary = json.loads(result.stdout)
    assert summary["input"] == "x.pred.zarr" and summary["n_samples"] == 6  # frames 0, 4, 8 of 2 episodes of 12
    for key in ("mpjpe_mm", "mwte_mm", "pa_mpjpe_mm", "d_ho_mm"):
        assert math.isfinite(summary[key]), key
    preds = open_predictions(root / "x.pred.zarr")
    assert preds.pred.shape == (6, H, JAAS_DIM) and preds.object_points is not None
    assert preds.source_store == str(root / "x.zarr") and preds.checkpoint == str(root / run.checkpoint)
    assert "6 samples (every 4 frames of 2 episodes)" in result.stderr


# ---- in process -----------------------------------------------------------------------------------------------


def episode(e: int, frames: int) -> Episode:
    """Slot 0 = 100 e + t (so rows can be told apart); the right wrist and fingers observed; an object moving."""
    rng = np.random.default_rng(e)
    jaas = np.zeros((frames, JAAS_DIM), np.float32)
    jaas[:, :54] = rng.normal(0, 0.2, (frames, 54))
    jaas[:, 0] = 100 * e + np.arange(frames)
    mask = np.zeros((frames, JAAS_DIM), bool)
    mask[:, :54] = True
    angle = 0.3 * np.arange(frames)
    pose = np.zeros((frames, 7), np.float32)
    pose[:, :3] = [0.1 * e, 0.2, 0.01]
    pose[:, 3], pose[:, 6] = np.cos(angle / 2), np.sin(angle / 2)  # turning about z
    return Episode(
        jaas=jaas,
        jaas_mask=mask,
        native=np.zeros((frames, 3), np.float32),
        domain=f"d{e}",
        task=f"task{e}",
        instruction=["pick up the ball", "open the drawer"][e],
        image=rng.integers(0, 256, (frames, 16, 16, 3), dtype=np.uint8),
        object_points=rng.normal(0, 0.02, (5, 3)).astype(np.float32),
        object_pose=pose,
    )


@pytest.fixture(scope="module")
def toy(tmp_path_factory) -> tuple[str, str]:
    """A two-episode store and a checkpoint of a tiny policy with random weights (every part reads its input)."""
    root = tmp_path_factory.mktemp("toy")
    url = write_store(
        str(root / "toy.zarr"), [episode(e, n) for e, n in enumerate(LENGTHS)], embodiment="mano", fps=10.0
    )
    torch.manual_seed(0)
    config = PolicyConfig(**TINY)
    model = AdvDexPolicy(config, policy_stats(open_store(url), config.horizon), ["d0", "d1"])
    with torch.no_grad():
        for p in model.parameters():
            p.normal_(0, 0.1)
    return url, str(save_checkpoint(root / "ckpt", model, extra_config={}))


def test_sample_frames_every_k():
    episodes, frames = sample_frames(np.array([6, 9, 10]), 4)
    assert episodes.tolist() == [0, 0, 1, 2] and frames.tolist() == [0, 4, 0, 0]
    assert sample_frames(np.array([3]), 1)[1].tolist() == [0, 1, 2]


def test_shapes_ground_truth_padding_and_object_points(toy, tmp_path):
    url, ckpt = toy
    code, out, err = invoke(
        main, "predict", "--ckpt", ckpt, url, "--every", "2", "--out", tmp_path / "p.zarr", "--batch", "2", "--quiet"
    )
    assert code == 0 and out == f"{tmp_path / 'p.zarr'}\n" and err == ""
    p = open_predictions(tmp_path / "p.zarr")
    assert p.sample_episode.tolist() == [0, 0, 0, 1, 1] and p.sample_frame.tolist() == [0, 2, 4, 0, 2]
    assert p.pred.shape == p.gt.shape == p.mask.shape == (5, H, JAAS_DIM) and p.state.shape == (5, JAAS_DIM)
    assert p.sample_task.tolist() == ["task0"] * 3 + ["task1"] * 2 and p.sample_domain.tolist()[3] == "d1"
    assert p.source_store == url and p.checkpoint == ckpt
    assert zarr.open_group(str(tmp_path / "p.zarr"), mode="r").attrs["format"] == "jaas-predictions"
    assert p.state[:, 0].tolist() == [0, 2, 4, 100, 102]
    # gt = frames t+1 .. t+4, the episode's last frame repeated; mask False on the repeated rows
    assert p.gt[:, :, 0].tolist() == [
        [1, 2, 3, 4],
        [3, 4, 5, 5],
        [5, 5, 5, 5],
        [101, 102, 102, 102],
        [102, 102, 102, 102],
    ]
    valid = p.mask.any(axis=2)
    assert valid.tolist() == [[1, 1, 1, 1], [1, 1, 1, 0], [1, 0, 0, 0], [1, 1, 0, 0], [0, 0, 0, 0]]
    assert not p.mask[valid][:, 54:].any() and p.mask[valid][:, :54].all()
    assert np.isfinite(p.pred).all() and not p.pred[:, :, 54:].any() and p.pred[:, :, :54].std() > 0
    # object points: the episode's points moved by the object's pose at the sample's frame
    store = open_store(url)
    points, pose = store.arrays.object_points[:], store.load("object_pose")
    row = 6 + 2  # episode 1, frame 2
    expected = points[1] @ quat_to_matrix(pose[row, 3:]).T + pose[row, :3]
    assert np.allclose(p.object_points[4], expected, atol=1e-6)
    assert not np.allclose(p.object_points[0], p.object_points[1])  # the object turned between frames 0 and 2


def test_predictions_do_not_depend_on_batching_or_every_and_horizon_cuts(toy, tmp_path):
    url, ckpt = toy
    a = open_predictions(predict_store(ckpt, url, str(tmp_path / "a.zarr"), every=1, batch_size=3)["out"])
    b = open_predictions(predict_store(ckpt, url, str(tmp_path / "b.zarr"), every=2, horizon=2)["out"])
    assert len(a) == sum(LENGTHS) and b.pred.shape == (5, 2, JAAS_DIM)
    pick = [0, 2, 4, 6, 8]  # the every-2 samples among all nine
    assert np.allclose(a.pred[pick, :2], b.pred, atol=1e-5) and np.array_equal(a.gt[pick, :2], b.gt)
    c = open_predictions(predict_store(ckpt, url, str(tmp_path / "c.zarr"), seed=1)["out"])
    assert not np.allclose(a.pred, c.pred)


def test_checkpoint_policy_reseed_and_act_batch(toy):
    url, ckpt = toy
    item = open_store(url).episode(0)
    observation = {
        "image": item.image[1],
        "state": item.jaas[1],
        "state_mask": item.jaas_mask[1],
        "instruction": item.instruction,
    }
    policy, other = CheckpointPolicy(ckpt, seed=0), CheckpointPolicy(ckpt, seed=5)
    policy.reseed(5)
    policy.reset("t", item.instruction)
    other.reset("t", item.instruction)
    chunk, mask = policy.act(observation)
    assert np.array_equal(chunk, other.act(observation)[0]) and mask.shape == (JAAS_DIM,)
    other.reset("t", item.instruction)
    chunks, masks = other.act_batch(item.image[1:2], item.jaas[1:2], item.jaas_mask[1:2], [item.instruction])
    assert chunks.shape == (1, H, JAAS_DIM) and np.array_equal(chunks[0], chunk) and np.array_equal(masks[0], mask)


def test_predictions_of_a_state_history_policy_see_the_frames_before(toy, tmp_path):
    """state_history = 3: the prediction at frame t is the model's on history [t-2, t-1] of the same episode (the
    first frame repeated before the start), as the training windows and the runner's observe() give it."""
    url, _ = toy
    torch.manual_seed(0)
    config = PolicyConfig(**{**TINY, "state_history": 3})
    model = AdvDexPolicy(config, policy_stats(open_store(url), config.horizon), ["d0", "d1"])
    with torch.no_grad():
        for p in model.parameters():
            p.normal_(0, 0.1)
    ckpt = str(save_checkpoint(tmp_path / "ckpt3", model, extra_config={}))
    preds = open_predictions(predict_store(ckpt, url, str(tmp_path / "h.zarr"), every=1)["out"])
    policy, item = CheckpointPolicy(ckpt), open_store(url).episode(0)
    for k, t in enumerate(range(LENGTHS[0])):
        past = [max(f, 0) for f in (t - 2, t - 1)]
        chunk, _ = policy.act_batch(
            item.image[t : t + 1],
            item.jaas[t : t + 1],
            item.jaas_mask[t : t + 1],
            [item.instruction],
            noise=sample_noise(0, 0, t, (H, JAAS_DIM))[None],
            histories=item.jaas[past][None],
            history_masks=item.jaas_mask[past][None],
        )
        assert np.allclose(preds.pred[k], chunk[0], atol=1e-5), t


def test_bad_input_is_one_line_and_exit_2(toy, tmp_path):
    url, ckpt = toy
    v2 = shutil.copytree(url, tmp_path / "v2.zarr")
    zarr.open_group(str(v2), mode="r+").attrs["jaas_version"] = 2
    noimg = shutil.copytree(url, tmp_path / "noimg.zarr")
    shutil.rmtree(noimg / "data" / "image")
    broken = shutil.copytree(ckpt, tmp_path / "broken")
    (broken / "stats.json").write_text("{}")
    (tmp_path / "taken.zarr").mkdir()
    cases = [
        ([url, "--every", "0"], "--every must be a positive integer, got 0"),
        ([url, "--ckpt", tmp_path / "nope"], "nope: no such checkpoint directory"),
        ([url, "--ckpt", broken], "stats.json does not match its sha256 in MANIFEST.json"),
        ([v2], "v2.zarr: attribute jaas_version is 2, expected 1"),
        ([noimg], "noimg.zarr: the store has no data/image"),
        ([url, "--horizon", "5"], "--horizon must be in 1..4 (the checkpoint's horizon), got 5"),
        ([url, "--device", "tpu"], "--device must be auto, cpu, cuda or cuda:N, got 'tpu'"),
        ([url, "--batch", "0"], "--batch must be a positive integer, got 0"),
        ([url, "--threads", "0"], "--threads must be a positive integer, got 0"),
        ([url, url], "Got unexpected extra argument"),
        ([url, "--out", tmp_path / "taken.zarr"], "taken.zarr exists; pass --overwrite to replace it"),
    ]
    for args, message in cases:
        full = ["predict", *args, *([] if "--ckpt" in args else ["--ckpt", ckpt])]
        if "--out" not in args:
            full += ["--out", tmp_path / "out.zarr"]
        code, out, err = invoke(main, *full, "--quiet")
        assert code == 2 and out == "", args
        assert err.startswith("error: ") and err.count("\n") == 1 and message in err, (args, err)
        assert not (tmp_path / "out.zarr").exists()
    code, _, err = invoke(main, "predict", "--ckpt", "-", "--out", tmp_path / "o.zarr", stdin=f"{ckpt}\n")
    assert code == 2 and "--ckpt - reads the checkpoint from stdin, so give STORE as an argument" in err
    code, out, _ = invoke(
        main, "predict", "--ckpt", "-", url, "--out", tmp_path / "o.zarr", "--quiet", stdin=f"{ckpt}\n"
    )
    assert code == 0 and out == f"{tmp_path / 'o.zarr'}\n"


@needs_exe
def test_trials_of_the_trained_checkpoint(chain):  # last: the trials ran meanwhile, in the background
    run, trials = chain
    root = run.root
    out, err = trials.communicate()
    assert trials.returncode == 0, err
    assert out == "r/summary.json\n"
    summary = json.loads((root / "r" / "summary.json").read_text())
    assert summary["policy"] == run.checkpoint and summary["complete"] and summary["plan_size"] == 2
    task = summary["tasks"]["push_cube"]
    assert task["n_trials"] == 2 and task["n_error"] == 0 and 0 <= task["success_rate"] <= 1
    records = [json.loads(line) for line in (root / "r" / "trials.jsonl").read_text().splitlines()]
    assert [r["trial"] for r in records] == [0, 1] and all(1 <= r["steps"] <= 10 for r in records)  # 1 s at 10 Hz
