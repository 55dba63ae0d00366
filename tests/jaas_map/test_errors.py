"""Bad input: exit code 2, one line `error: ...` naming file, key and expected-vs-got, and no store left behind."""

import os
import shlex
import signal
import subprocess
import time

import numpy as np
import pytest
from tests.conftest import invoke

from jaas_map.cli import main


@pytest.fixture(autouse=True)
def in_tmp_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the commands name their inputs relative to it


def write(path, **arrays):
    np.savez(path, **arrays)
    return path


def convert_fails(tmp_path, args: str, *expected: str):
    result = invoke(main, *shlex.split(args), "--out", tmp_path / "out.zarr")
    assert result.code == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr
    for text in expected:
        assert text in lines[0], lines[0]
    assert not (tmp_path / "out.zarr").exists()
    assert result.stdout == ""
    return lines[0]


def test_missing_key(tmp_path, mano_episode):
    del mano_episode["hand_pose"]
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "x.npz", "hand pose", "found keys")


def test_frames_disagree(tmp_path, mano_episode):
    mano_episode["transl"] = mano_episode["transl"][:-1]
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "'transl'", "11 frames, expected 12")


def test_wrong_trailing_shape(tmp_path, mano_episode):
    mano_episode["global_orient"] = np.zeros((12, 4))
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "'global_orient'", "(12, 4)", "expected (T, 3)")


def test_nan_names_the_frame(tmp_path, mano_episode):
    mano_episode["hand_pose"][7, 3] = np.nan
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "'hand_pose'", "NaN or Inf at frame 7")


def test_degrees_are_refused(tmp_path, mano_episode):
    mano_episode["hand_pose"] = np.degrees(mano_episode["hand_pose"]) + 30
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "degrees", "expected radians")


def test_quaternion_far_from_unit(tmp_path, mano_episode):
    pose = np.zeros((12, 7))
    pose[:, 3] = 1.0
    pose[4, 3:] = [2.0, 0, 0, 0]
    mano_episode["object_pose"] = pose
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "quaternion at frame 4", "unit norm")


@pytest.mark.parametrize("images", [np.zeros((12, 16, 16, 3), np.float32), np.zeros((12, 16, 16), np.uint8)])
def test_bad_images(tmp_path, mano_episode, images):
    mano_episode["images"] = images
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "'images'")


def test_pickle_is_never_loaded(tmp_path, mano_episode):
    mano_episode["meta"] = np.array([{"a": 1}], dtype=object)
    np.savez(tmp_path / "x.npz", **mano_episode, allow_pickle=True)
    convert_fails(tmp_path, "--from mano x.npz", "'meta'", "pickle")


def test_existing_out_needs_overwrite(tmp_path, mano_episode):
    write(tmp_path / "x.npz", **mano_episode)
    convert = ("--from", "mano", "x.npz", "--out", tmp_path / "out.zarr")
    assert invoke(main, *convert).code == 0
    result = invoke(main, *convert)
    assert result.code == 2 and "--overwrite" in result.stderr
    assert invoke(main, *convert, "--overwrite").code == 0


def test_unknown_embodiment(tmp_path, mano_episode):
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from shadow x.npz", "unknown embodiment 'shadow'", "mano", "dexh13")


def test_mapping_with_unknown_slot(tmp_path):
    from advdex_common.embodiments import shipped_mapping

    (tmp_path / "hand.yaml").write_text(shipped_mapping("dexh13").read_text().replace("ring.pip.z", "ring.tip.z"))
    write(tmp_path / "x.npz", qpos=np.zeros((5, 19)), fps=np.array(10.0))
    convert_fails(tmp_path, "--from hand:hand.yaml x.npz", "hand.yaml", "unknown finger slot 'ring.tip.z'")


def test_empty_input(tmp_path, mano_episode):
    for key in ("global_orient", "hand_pose", "transl"):
        mano_episode[key] = mano_episode[key][:0]
    for key in ("images", "tactile"):
        del mano_episode[key]
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "has no frames")
    os.mkdir(tmp_path / "empty")
    convert_fails(tmp_path, "--from mano empty", "holds no .npz")
    result = invoke(main, "--from", "mano", stdin="")
    assert result.code == 2 and "stdin was empty" in result.stderr


def test_pca_pose_is_refused(tmp_path, mano_episode):
    mano_episode["hand_pose"] = np.zeros((12, 12))
    write(tmp_path / "x.npz", **mano_episode)
    convert_fails(tmp_path, "--from mano x.npz", "PCA", "does not ship")


def test_mean_pose_needs_hands_mean(tmp_path, mano_episode):
    write(tmp_path / "x.npz", **mano_episode, flat_hand_mean=np.array(False))
    convert_fails(tmp_path, "--from mano x.npz", "hands_mean")


def test_sigkill_leaves_no_partial_store(tmp_path):
    frames = 20000
    rng = np.random.default_rng(0)
    for k in range(60):
        write(
            tmp_path / f"ep{k:03d}.npz",
            global_orient=rng.normal(size=(frames, 3)) * 0.1,
            hand_pose=rng.normal(size=(frames, 45)) * 0.1,
            transl=rng.normal(size=(frames, 3)) * 0.1,
            fps=np.array(30.0),
        )
    out = tmp_path / "big.zarr"
    proc = subprocess.Popen(
        ["jaas-map", "--from", "mano", str(tmp_path), "--out", str(out)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.time() + 60
    while time.time() < deadline and not any(p.name.startswith(".big.zarr") for p in tmp_path.iterdir()):
        time.sleep(0.05)  # wait until the writer has started its temporary store
    time.sleep(0.5)
    assert proc.poll() is None, "conversion finished before it could be killed; make the input larger"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists()
