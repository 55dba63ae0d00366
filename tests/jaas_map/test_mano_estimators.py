"""``--from mano`` on fits as estimators write them: rotation matrices, per-hand validity, betas."""

import pickle
import re
import sys
import tempfile
import types
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.errors import InputError
from advdex_common.rotations import euler_xyz_to_matrix
from advdex_common.skeleton import j0 as template_j0
from advdex_common.store import open_store
from jaas_map.convert import ConvertOptions, convert
from jaas_map.inspect_store import summarize

FRAMES = 3

# unit quaternions of rotations by less than pi - 1e-3: there axis-angle is unique, so both inputs must give
# the same native vectors too, not only the same rotations
quaternions = arrays(np.float64, (FRAMES * 16, 4), elements=st.floats(-1, 1)).filter(
    lambda q: (np.linalg.norm(q, axis=1) > 0.1).all()
)


def as_rotvec(quats: np.ndarray) -> np.ndarray:
    rotvec = Rotation.from_quat(quats).as_rotvec()
    angle = np.linalg.norm(rotvec, axis=1, keepdims=True)
    return np.where(angle > np.pi - 1e-3, rotvec * (np.pi - 1e-3) / angle, rotvec)


def assert_same_jaas(got: np.ndarray, expected: np.ndarray) -> None:
    """Equal to 1e-6, the finger joints compared as rotations: near a half turn the Euler triple of one rotation
    has two forms ((a, b, c) and (a + pi, pi - b, c + pi)), and float noise may pick either."""
    joints = np.zeros(jaas.JAAS_DIM, bool)
    for side in jaas.HANDS:
        joints[jaas.hand_slice(side)][jaas.FINGER_JOINTS] = True
    np.testing.assert_allclose(got[:, ~joints], expected[:, ~joints], atol=1e-6)
    as_matrices = lambda x: euler_xyz_to_matrix(x[:, joints].reshape(len(x), -1, 3))  # noqa: E731
    np.testing.assert_allclose(as_matrices(got), as_matrices(expected), atol=1e-6)


def convert_in(folder: Path, name: str, mano_model: str | None = None, **arrays):
    """The store of one MANO file with ``arrays``, converted in this process (a CLI run costs seconds)."""
    np.savez(folder / f"{name}.npz", **{"fps": np.array(30.0), **arrays})
    options = ConvertOptions("mano", quiet=True, mano_model=mano_model)
    return open_store(convert([str(folder / f"{name}.npz")], str(folder / f"{name}.zarr"), options))


def refused(folder: Path, expected: str, mano_model: str | None = None, **arrays) -> None:
    with pytest.raises(InputError, match=re.escape(expected)):
        convert_in(folder, "refused", mano_model, **arrays)


@settings(max_examples=8, deadline=None)
@given(quaternions, st.sampled_from(["one", "batched"]))
def test_axis_angle_and_matrices_give_the_same_store(quats, orient_form):
    rotvec = as_rotvec(quats).reshape(FRAMES, 16, 3)
    matrices = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(FRAMES, 16, 3, 3)
    transl = np.linspace(0, 0.3, FRAMES * 3).reshape(FRAMES, 3)
    orient_matrices = matrices[:, :1] if orient_form == "batched" else matrices[:, 0]  # HaMeR: (T, 1, 3, 3)
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        a = convert_in(
            folder, "aa", global_orient=rotvec[:, 0], hand_pose=rotvec[:, 1:].reshape(FRAMES, 45), transl=transl
        )
        m = convert_in(folder, "mat", global_orient=orient_matrices, hand_pose=matrices[:, 1:], transl=transl)
        assert_same_jaas(m.load("jaas"), a.load("jaas"))
        np.testing.assert_allclose(m.load("native"), a.load("native"), atol=1e-6)
        assert (m.load("jaas_mask") == a.load("jaas_mask")).all()


def test_a_matrix_that_is_no_rotation_is_refused(tmp_path, mano_episode):
    pose = Rotation.from_rotvec(mano_episode["hand_pose"].reshape(-1, 3)).as_matrix().reshape(12, 15, 3, 3)
    pose[4, 2] *= 1.5
    refused(tmp_path, "'hand_pose' at frame 4, joint 2 is not a rotation matrix", **{**mano_episode, "hand_pose": pose})
    reflection = Rotation.from_rotvec(mano_episode["global_orient"]).as_matrix() * -1  # det -1
    refused(
        tmp_path,
        "'global_orient' at frame 0 is not a rotation matrix (|R^T R - I| = 0, det -1.000)",
        **{**mano_episode, "global_orient": reflection},
    )


def test_per_hand_validity_masks_each_hand_and_a_hand_never_seen_is_not_observed(tmp_path, mano_episode):
    both = {f"{s}_{k}": mano_episode[k] for s in jaas.HANDS for k in ("global_orient", "hand_pose", "transl")}
    right_valid = np.ones(12, bool)
    right_valid[[2, 5]] = False
    valid = np.ones(12, bool)
    valid[7] = False
    store = convert_in(tmp_path, "two", **both, right_valid=right_valid, left_valid=np.zeros(12, bool), valid=valid)
    mask = store.load("jaas_mask")
    right, left = mask[:, jaas.hand_slice("right")], mask[:, jaas.hand_slice("left")]
    assert not left.any()
    seen = right_valid & valid
    assert right[seen].all() and not right[~seen].any()
    refused(tmp_path, "'left_valid' has shape (11,), expected (12,)", **both, left_valid=np.ones(11, bool))


def synthetic_model(seed: int) -> dict:
    """A stand-in for a MANO model file's shape part (a real one is licensed): 40 vertices, 10 betas."""
    rng = np.random.default_rng(seed)
    regressor = rng.random((16, 40))
    return {
        "v_template": rng.normal(0, 0.05, (40, 3)),
        "shapedirs": rng.normal(0, 0.01, (40, 3, 10)),
        "J_regressor": regressor / regressor.sum(1, keepdims=True),
    }


def expected_j0(model: dict, betas: np.ndarray) -> np.ndarray:
    return model["J_regressor"][0] @ (model["v_template"] + model["shapedirs"] @ betas)


def pickle_like_the_official_file(model: dict, path: Path) -> None:
    """As MANO_RIGHT.pkl is made: shapedirs a chumpy array (faked here: no chumpy), J_regressor scipy csc."""
    chumpy, chumpy_ch = types.ModuleType("chumpy"), types.ModuleType("chumpy.ch")
    ch = type("Ch", (), {"__module__": "chumpy.ch"})
    chumpy_ch.Ch = ch
    sys.modules.update({"chumpy": chumpy, "chumpy.ch": chumpy_ch})
    try:
        shapedirs = ch()
        shapedirs.x = model["shapedirs"]
        payload = {**model, "shapedirs": shapedirs, "J_regressor": scipy.sparse.csc_matrix(model["J_regressor"])}
        path.write_bytes(pickle.dumps(payload, protocol=2))
    finally:
        del sys.modules["chumpy"], sys.modules["chumpy.ch"]


def test_betas_give_the_subjects_wrist_joint_with_a_mano_model_and_a_note_without(tmp_path, mano_episode):
    betas = np.linspace(-1, 1, 10)
    wrist = mano_episode["transl"]
    plain = convert_in(tmp_path, "plain", **mano_episode, betas=betas)
    assert any("betas ignored" in note and "--mano-model" in note for note in summarize(plain)["notes"])
    np.testing.assert_allclose(plain.load("jaas")[:, :3], wrist + template_j0(), atol=1e-6)
    right, left = synthetic_model(0), synthetic_model(1)
    (tmp_path / "npz").mkdir()
    np.savez(tmp_path / "npz" / "MANO_RIGHT.npz", **right)
    (tmp_path / "pkl").mkdir()
    pickle_like_the_official_file(right, tmp_path / "pkl" / "MANO_RIGHT.pkl")
    pickle_like_the_official_file(left, tmp_path / "pkl" / "MANO_LEFT.pkl")
    for folder in ("npz", "pkl"):
        store = convert_in(tmp_path, folder, str(tmp_path / folder), **mano_episode, betas=np.tile(betas, (12, 1)))
        np.testing.assert_allclose(store.load("jaas")[:, :3], wrist + expected_j0(right, betas), atol=1e-6)
        assert not summarize(store)["notes"]
    store = convert_in(tmp_path, "left", str(tmp_path / "pkl"), **{**mano_episode, "side": "left"}, betas=betas)
    np.testing.assert_allclose(store.load("jaas")[:, 54:57], wrist + expected_j0(left, betas), atol=1e-6)
    refused(tmp_path, "must be a directory", str(tmp_path / "npz" / "MANO_RIGHT.npz"), **mano_episode, betas=betas)
