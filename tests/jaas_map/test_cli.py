"""The README's commands, run through the installed console scripts."""

import json

import numpy as np
import pytest
from tests.jaas_map.conftest import run

from advdex_common import jaas
from advdex_common.store import open_store


@pytest.mark.parametrize("fmt", ["mano", "dexh13", "gripper"])
def test_example_pipe_inspect(tmp_path, fmt):
    result = run(f"jaas-map example {fmt} --out ex -n 2 --frames 15 | jaas-map --from {fmt} | jaas-map inspect --json",
                 tmp_path, check=True)  # fmt: skip
    summary = json.loads(result.stdout)
    assert summary["episodes"] == 2 and summary["frames"] == 30
    assert summary["image"] == [64, 64, 3] and summary["object_points"] == [256, 3]
    assert summary["tasks"] == {"toy_grasp": {"episodes": 2, "frames": 30}}
    expected = {"mano": 1.0, "dexh13": 25 / 54, "gripper": 11 / 54}[fmt]
    right = [summary["mask_coverage"][n] for n in jaas.SLOT_NAMES[:54]]
    assert np.mean(right) == pytest.approx(expected)
    assert (tmp_path / "ex" / f"{fmt}_000.jaas.zarr").is_dir()  # default: beside the first input


def test_store_contents_match_the_mapping(tmp_path):
    from advdex_common.embodiments import get_embodiment

    paths = run("jaas-map example dexh13 --out ex -n 1 --frames 10", tmp_path, check=True).stdout.split()
    out = run(f"jaas-map --from dexh13 {paths[0]} --domain dexh13_teleop --task t --instruction 'do it' --fps 5",
              tmp_path, check=True).stdout.strip()  # fmt: skip
    store = open_store(str(tmp_path / out))
    qpos = np.load(tmp_path / paths[0])["qpos"]
    expected, mask = get_embodiment("dexh13").to_jaas(np.concatenate([qpos, np.zeros_like(qpos)], 1), ("right",))
    np.testing.assert_allclose(store.load("jaas"), expected, atol=1e-6)
    assert (store.load("jaas_mask") == mask).all()
    assert store.domains == ["dexh13_teleop"] and store.tasks == ["t"] and store.instructions == ["do it"]
    assert store.fps == 5


def test_validate_and_merge(tmp_path):
    run("jaas-map example mano --out m -n 2 --frames 8 | jaas-map --from mano --out a.zarr", tmp_path, check=True)
    run("jaas-map example gripper --out g -n 3 --frames 8 | jaas-map --from gripper --out b.zarr", tmp_path, check=True)
    result = run("jaas-map merge a.zarr b.zarr --out c.zarr", tmp_path)
    assert result.returncode == 2 and "a.zarr has tactile but b.zarr lacks it" in result.stderr  # MANO has tactile
    result = run("jaas-map merge a.zarr b.zarr --out c.zarr --drop-partial | jaas-map validate", tmp_path, check=True)
    assert result.stdout.strip() == "c.zarr"
    store = open_store(str(tmp_path / "c.zarr"))
    assert store.n_episodes == 5 and store.domains == ["human"] * 2 + ["gripper"] * 3
    assert store.embodiment == "mixed" and not store.has_tactile and store.has_images
    (tmp_path / "c.zarr" / "zarr.json").write_text("{}")
    result = run("jaas-map validate c.zarr", tmp_path)
    assert result.returncode == 2 and result.stderr.startswith("error: ")


def test_two_hand_mano(tmp_path, mano_episode):
    both = {
        f"{side}_{k}": mano_episode[k] for side in ("right", "left") for k in ("global_orient", "hand_pose", "transl")
    }
    np.savez(tmp_path / "two.npz", **both, fps=np.array(30.0))
    out = run("jaas-map --from mano two.npz", tmp_path, check=True).stdout.strip()
    assert out == "two.jaas.zarr"
    store = open_store(str(tmp_path / out))
    assert store.load("jaas_mask").all()


def test_arctic_style_aliases(tmp_path, mano_episode):
    np.savez(tmp_path / "a.npz", rot=mano_episode["global_orient"], pose=mano_episode["hand_pose"],
             trans=mano_episode["transl"], shape=np.zeros(10), fps=np.array(30.0))  # fmt: skip
    run("jaas-map --from mano a.npz --out a.zarr", tmp_path, check=True)
    full = np.concatenate([mano_episode["global_orient"], mano_episode["hand_pose"]], 1)
    np.savez(tmp_path / "h.npz", poseCoeff=full, handTrans=mano_episode["transl"], fps=np.array(30.0))
    run("jaas-map --from mano h.npz --out h.zarr", tmp_path, check=True)
    np.testing.assert_allclose(
        open_store(str(tmp_path / "a.zarr")).load("jaas"), open_store(str(tmp_path / "h.zarr")).load("jaas")
    )
