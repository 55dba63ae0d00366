"""Table 1's d_h-o is the minimum distance from the predicted fingers of each episode's *first* chunk to the
target's points: checked against that distance computed by hand on a tiny prediction store."""

import numpy as np
import pytest

from advdex_common.jaas import HAND_DIM, JAAS_DIM, WRIST_R6D, WRIST_T
from advdex_common.kinematics import jaas_keypoints
from advdex_common.predictions import open_predictions, write_predictions
from advdex_tables import table1
from advdex_tables.profiles import get_profile

H = 3
POINTS = np.array([[0.10, 0.0, 0.05], [0.12, 0.02, 0.05], [0.11, -0.02, 0.06]], np.float32)


def hand_at(position) -> np.ndarray:
    """A right hand, flat, identity wrist rotation, at ``position``; the left hand absent (zeros)."""
    vector = np.zeros(JAAS_DIM, np.float32)
    vector[WRIST_T] = position
    vector[WRIST_R6D] = [1, 0, 0, 0, 1, 0]
    return vector


@pytest.fixture
def tiny(tmp_path):
    """Two episodes, chunks at frames 0 and 2: the first chunks far from the object, the later ones on it."""
    samples = [(0, 0, (-0.2, 0.0, 0.25)), (0, 2, (0.05, 0.0, 0.08)), (1, 0, (-0.15, 0.1, 0.2)), (1, 2, (0.06, 0, 0.07))]
    state = np.stack([hand_at(p) for _, _, p in samples])
    step = np.array([0.02, 0.0, -0.01], np.float32)
    pred = np.stack([[hand_at(np.add(p, k * step)) for k in range(H)] for _, _, p in samples])
    mask = np.zeros(pred.shape, bool)
    mask[..., :HAND_DIM] = True
    url = write_predictions(
        str(tmp_path / "tiny.pred.zarr"),
        pred=pred,
        gt=pred + 0.01,
        mask=mask,
        state=state,
        sample_episode=np.array([e for e, _, _ in samples]),
        sample_frame=np.array([f for _, f, _ in samples]),
        object_points=np.broadcast_to(POINTS, (len(samples), *POINTS.shape)),
        source_store="tiny.jaas.zarr",
        checkpoint="none",
    )
    return open_predictions(url), pred, state


def by_hand(chunks: np.ndarray) -> float:
    """Mean over samples of the minimum distance (mm) of the right hand's finger keypoints (not the wrist) over
    the chunk's frames to the points, by brute force."""
    fingers = jaas_keypoints(chunks.astype(np.float64))[:, :, 0, 1:]  # (M, H, 20, 3)
    distances = np.linalg.norm(fingers[..., None, :] - POINTS.astype(np.float64), axis=-1)
    return float(1000 * distances.reshape(len(chunks), -1).min(1).mean())


def test_d_ho_is_the_first_chunks_distance(tiny):
    store, pred, state = tiny
    cells = table1.score([store], get_profile("smoke"))
    first = np.array([0, 2])  # the samples at frame 0
    assert cells["d_h-o"]["value"] == pytest.approx(by_hand(pred[first]), abs=1e-3)
    assert cells["d_h-o"]["value"] > by_hand(pred) + 20  # not the mean over every chunk: those reach the object
    assert cells["d_h-o init"]["value"] == pytest.approx(by_hand(state[first, None]), abs=1e-3)
    assert cells["d_h-o"]["n_samples"] == 2 and cells["MPJPE"]["n_samples"] == 4
    low, high = cells["d_h-o"]["ci95"]
    assert low <= cells["d_h-o"]["value"] <= high


def test_seeds_are_pooled_and_kept_apart(tiny):
    store, pred, _ = tiny
    moved = table1.hold_still(store)  # another "seed": the state held still
    cells = table1.score([store, moved], get_profile("smoke"))
    seed0, seed1 = cells["d_h-o"]["per_seed"]
    assert seed0 == pytest.approx(by_hand(pred[[0, 2]]), abs=1e-3)
    assert cells["d_h-o"]["value"] == pytest.approx((seed0 + seed1) / 2, abs=1e-3)  # two samples each


def test_hold_still_row_predicts_the_state(tiny):
    store, _, state = tiny
    held = table1.hold_still(store)
    assert np.array_equal(held.pred, np.repeat(state[:, None], H, axis=1))
    assert table1.score([held], get_profile("smoke"))["MPJPE"]["value"] > 0
