"""Every target of advdex-tables at the smoke profile, end to end, in one process and one work folder (stages
are shared between targets, as in a user's runs): the result files, their provenance, Table 1's first-chunk
d_h-o against a hand computation on its predictions, the leakage rule, resuming, and the profiles that wait."""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: it picks its GL backend then

import json
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import invoke, shell

from advdex_common.kinematics import jaas_keypoints
from advdex_common.predictions import open_predictions
from advdex_tables.cli import main
from advdex_tables.commands import Log
from advdex_tables.data import check_no_leakage
from advdex_tables.profiles import get_profile
from advdex_tables.training import saved_step, train

TARGETS = ("table1", "tsne", "table2", "table3", "fewshot")


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    root = tmp_path_factory.mktemp("tables")
    for target in TARGETS:
        result = invoke(
            main, target, "--profile", "smoke", "--work", root / "work", "--results", root / "results", "--quiet"
        )
        assert result.code == 0, result.stderr
    return root


def load(smoke: Path, target: str) -> dict:
    return json.loads((smoke / "results" / f"{target}.json").read_text())


@pytest.mark.parametrize("target", TARGETS)
def test_every_target_writes_its_table_with_provenance(smoke, target):
    result = load(smoke, target)
    provenance = result["provenance"]
    assert provenance["target"] == target and provenance["profile"] == "smoke" and provenance["seeds"] == [0]
    assert provenance["commit"] and provenance["machine"]["cpus"] >= 1
    tools = {c["command"].split()[0] for c in provenance["commands"]}
    assert tools <= {"advdex-eval", "advdex-train", "jaas-map"} and "advdex-train" in tools
    text = (smoke / "results" / f"{target}.md").read_text()
    assert "**Smoke profile**" in text and "they mean nothing" in text and provenance["commit"] in text
    for figure in result.get("figures", []):
        assert Path(figure).stat().st_size > 1000


def test_table1_has_the_papers_rows_and_intervals(smoke):
    rows = load(smoke, "table1")["rows"]
    assert list(rows) == ["hold still", "VITRA", "w/o OmniShare", "w/o Adv", "Ours"]
    for split in ("OmniShare-Unseen", "HOI4D"):
        for metric in ("d_h-o", "MPJPE", "MWTE", "d_h-o init"):
            cell = rows["Ours"][split][metric]
            assert cell["ci95"][0] <= cell["value"] <= cell["ci95"][1]
    text = (smoke / "results" / "table1.md").read_text()
    assert "(paper 3.2)" in text and "Of the paper's orderings" in text and "(paper 22.4)" in text


def test_table1_d_ho_is_the_first_chunks_distance_by_hand(smoke):
    """Ours on OmniShare-Unseen: the mean over episodes of the minimum distance of the predicted fingers of the
    chunk at frame 0 to the target's points, computed here by brute force from the prediction store."""
    store = open_predictions(str(smoke / "work" / "predictions" / "ours-seed0-omnishare-2.pred.zarr"))
    first = store.sample_frame == 0
    assert first.sum() == 2 and len(store) > 2  # two episodes, more chunks than their first
    fingers = jaas_keypoints(store.pred[first].astype(np.float64))[:, :, 0, 1:]  # right hand, not the wrist
    kept = store.mask[first][:, :, :9].all(-1)  # frames whose wrist slots the ground truth keeps
    distances = []
    for sample in range(first.sum()):
        points = store.object_points[first][sample].astype(np.float64)
        points = points[np.isfinite(points).all(-1)]
        chunk = fingers[sample][kept[sample]].reshape(-1, 3)
        distances.append(np.linalg.norm(chunk[:, None] - points[None], axis=-1).min())
    table = load(smoke, "table1")["rows"]["Ours"]["OmniShare-Unseen"]["d_h-o"]["value"]
    assert table == pytest.approx(1000 * np.mean(distances), abs=1e-3)


def test_a_second_run_resumes_every_stage(smoke):
    before = load(smoke, "table1")
    assert (
        invoke(
            main, "table1", "--profile", "smoke", "--work", smoke / "work", "--results", smoke / "results", "--quiet"
        ).code
        == 0
    )
    after = load(smoke, "table1")
    assert all(c["skipped"] for c in after["provenance"]["commands"])
    assert after["rows"] == before["rows"]


def test_the_evaluation_splits_never_train(smoke):
    stores = smoke / "work" / "stores"
    check_no_leakage(
        [stores / f"{s}-2.jaas.zarr" for s in ("glove", "video", "gripper")],
        {"OmniShare-Unseen": stores / "omnishare-2.jaas.zarr"},
    )
    with pytest.raises(AssertionError, match="leakage"):
        check_no_leakage([stores / "hoi4d-2.jaas.zarr"], {"HOI4D": stores / "hoi4d-2.jaas.zarr"})


def test_closed_loop_cells_count_their_trials(smoke):
    for target, columns in (("table2", 7), ("table3", 4), ("fewshot", 2)):
        rows = load(smoke, target)["rows"]
        assert all(len(cells) == columns and all(c["n_trials"] == 1 for c in cells.values()) for cells in rows.values())
    assert "(paper 80.0)" in (smoke / "results" / "table2.md").read_text()


@pytest.mark.parametrize("target", ["table2", "table3", "fewshot"])
def test_closed_loop_targets_wait_for_the_learning_recipe(tmp_path, target):
    result = invoke(main, target, "--profile", "small", "--work", tmp_path / "w", "--results", tmp_path / "r")
    assert result.one_line_error and "waits for the learning issue's recipe" in result.stderr
    assert not (tmp_path / "r" / f"{target}.json").exists() and not (tmp_path / "w").exists()


def test_the_installed_command_waits_too(tmp_path):
    run = shell("advdex-tables table3 --profile small --work w --results r", tmp_path)
    assert run.returncode == 2 and run.stderr.startswith("error: table3 at PROFILE=small waits") and run.stdout == ""


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--profile", "huge"], "unknown profile 'huge'; expected one of smoke, small, paper"),
        (["--profile", "smoke", "--seeds", "0,x"], "--seeds must be whole numbers"),
        (["--profile", "smoke", "--seeds", "1,1"], "--seeds must be distinct"),
    ],
)
def test_bad_options_are_one_line(tmp_path, args, message):
    result = invoke(main, "table1", *args, "--work", tmp_path / "w")
    assert result.one_line_error and message in result.stderr and not (tmp_path / "w").exists()


def test_a_training_cut_short_goes_on_with_resume(smoke, tmp_path):
    """A checkpoint short of its steps (a run killed after a save) is resumed, one at its steps is done."""
    log, stores, ckpt = Log(), [(smoke / "work" / "stores" / "glove-2.jaas.zarr", 1)], tmp_path / "run"
    train(log, ckpt, "ours", stores, get_profile("smoke"), steps=2)
    train(log, ckpt, "ours", stores, get_profile("smoke"), steps=4)
    train(log, ckpt, "ours", stores, get_profile("smoke"), steps=4)
    assert saved_step(ckpt) == 4
    assert [("--resume" in c["command"], c["skipped"]) for c in log.commands] == [
        (False, False),
        (True, False),
        (False, True),
    ]
