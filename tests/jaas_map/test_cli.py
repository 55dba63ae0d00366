"""The README's pipes, run through the installed console scripts, and the conversions of its commands in
process."""

import json

import numpy as np
import pytest
from tests.conftest import invoke, shell

from advdex_common import jaas
from advdex_common.store import open_store
from jaas_map.cli import main


def jaas_map(*args, stdin: str = "") -> str:
    """``jaas-map ARGS`` in this process, which must succeed; its stdout."""
    result = invoke(main, *args, stdin=stdin)
    assert result.code == 0, result.stderr
    return result.stdout


def example_pipe_inspect(fmt: str, cwd, in_shell: bool) -> dict:
    """``jaas-map example FMT | jaas-map --from FMT | jaas-map inspect --json`` in a shell, or the same three
    commands in this process, each one's stdout the next one's stdin."""
    commands = [["example", fmt, "--out", "ex", "-n", "2", "--frames", "15"], ["--from", fmt], ["inspect", "--json"]]
    if in_shell:
        return json.loads(shell(" | ".join(f"jaas-map {' '.join(c)}" for c in commands), cwd, check=True).stdout)
    piped = ""
    for command in commands:
        piped = jaas_map(*command, stdin=piped)
    return json.loads(piped)


@pytest.mark.parametrize("fmt", ["mano", "dexh13", "gripper"])
def test_example_pipe_inspect(tmp_path, monkeypatch, fmt):
    monkeypatch.chdir(tmp_path)
    summary = example_pipe_inspect(fmt, tmp_path, in_shell=fmt == "mano")  # the README's pipe, as a user runs it
    assert summary["episodes"] == 2 and summary["frames"] == 30
    assert summary["image"] == [64, 64, 3] and summary["object_points"] == [256, 3]
    assert summary["tasks"] == {"toy_grasp": {"episodes": 2, "frames": 30}}
    expected = {"mano": 1.0, "dexh13": 25 / 54, "gripper": 11 / 54}[fmt]  # dexh13: its slot map's
    right = [summary["mask_coverage"][n] for n in jaas.SLOT_NAMES[:54]]
    assert np.mean(right) == pytest.approx(expected)
    assert (tmp_path / "ex" / f"{fmt}_000.jaas.zarr").is_dir()  # default: beside the first input


@pytest.mark.parametrize("finger_map", [None, "fingertips", "slots"])
def test_store_contents_match_the_mapping(tmp_path, finger_map):
    from advdex_retarget import mapped_embodiment

    paths = jaas_map("example", "dexh13", "--out", tmp_path / "ex", "-n", "1", "--frames", "10").split()
    options = [] if finger_map is None else ["--finger-map", finger_map]
    result = invoke(
        main,
        *("--from", "dexh13", paths[0], "--domain", "dexh13_teleop", "--task", "t", "--instruction", "do it"),
        *("--fps", "5", *options),
    )
    assert result.code == 0, result.stderr
    used = finger_map or "slots"  # the DexH13's default
    assert f"jaas-map: finger map {used} (" in result.stderr
    store = open_store(result.stdout.strip())
    assert store.attrs["provenance"]["finger_map"] == used
    qpos = np.load(paths[0])["qpos"]
    hand = mapped_embodiment("dexh13", used)
    expected, mask = hand.to_jaas(np.concatenate([qpos, np.zeros_like(qpos)], 1), ("right",))
    np.testing.assert_allclose(store.load("jaas"), expected, atol=1e-6)
    assert (store.load("jaas_mask") == mask).all()
    assert store.domains == ["dexh13_teleop"] and store.tasks == ["t"] and store.instructions == ["do it"]
    assert store.fps == 5


def test_mano_says_its_joints_map_slot_for_slot_and_a_gripper_refuses_the_fingertip_map(tmp_path):
    examples = jaas_map("example", "mano", "--out", tmp_path / "m", "-n", "1", "--frames", "8")
    result = invoke(main, "--from", "mano", "--out", tmp_path / "m.zarr", stdin=examples)
    assert result.code == 0 and "jaas-map: finger map slots (" in result.stderr
    assert open_store(str(tmp_path / "m.zarr")).attrs["provenance"]["finger_map"] == "slots"
    examples = jaas_map("example", "gripper", "--out", tmp_path / "g", "-n", "1", "--frames", "8")
    result = invoke(
        main, "--from", "gripper", "--finger-map", "fingertips", "--out", tmp_path / "g.zarr", stdin=examples
    )
    assert result.one_line_error and "fingertip mapping needs a robot hand" in result.stderr


def test_validate_and_merge(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for fmt, n, out in (("mano", "2", "a.zarr"), ("gripper", "3", "b.zarr")):
        examples = jaas_map("example", fmt, "--out", fmt, "-n", n, "--frames", "8")
        jaas_map("--from", fmt, "--out", out, stdin=examples)
    result = invoke(main, "merge", "a.zarr", "b.zarr", "--out", "c.zarr")
    assert result.code == 2 and "a.zarr has tactile but b.zarr lacks it" in result.stderr  # MANO has tactile
    result = shell("jaas-map merge a.zarr b.zarr --out c.zarr --drop-partial | jaas-map validate", tmp_path, check=True)
    assert result.stdout.strip() == "c.zarr"
    store = open_store(str(tmp_path / "c.zarr"))
    assert store.n_episodes == 5 and store.domains == ["human"] * 2 + ["gripper"] * 3
    assert store.embodiment == "mixed" and not store.has_tactile and store.has_images
    (tmp_path / "c.zarr" / "zarr.json").write_text("{}")
    result = invoke(main, "validate", "c.zarr")
    assert result.code == 2 and result.stderr.startswith("error: ")


def test_two_hand_mano(tmp_path, mano_episode):
    both = {
        f"{side}_{k}": mano_episode[k] for side in ("right", "left") for k in ("global_orient", "hand_pose", "transl")
    }
    np.savez(tmp_path / "two.npz", **both, fps=np.array(30.0))
    out = jaas_map("--from", "mano", tmp_path / "two.npz").strip()
    assert out == str(tmp_path / "two.jaas.zarr")
    store = open_store(out)
    assert store.load("jaas_mask").all()


def test_arctic_style_aliases(tmp_path, mano_episode):
    np.savez(
        tmp_path / "a.npz",
        rot=mano_episode["global_orient"],
        pose=mano_episode["hand_pose"],
        trans=mano_episode["transl"],
        shape=np.zeros(10),
        fps=np.array(30.0),
    )
    jaas_map("--from", "mano", tmp_path / "a.npz", "--out", tmp_path / "a.zarr")
    full = np.concatenate([mano_episode["global_orient"], mano_episode["hand_pose"]], 1)
    np.savez(tmp_path / "h.npz", poseCoeff=full, handTrans=mano_episode["transl"], fps=np.array(30.0))
    jaas_map("--from", "mano", tmp_path / "h.npz", "--out", tmp_path / "h.zarr")
    np.testing.assert_allclose(
        open_store(str(tmp_path / "a.zarr")).load("jaas"), open_store(str(tmp_path / "h.zarr")).load("jaas")
    )
