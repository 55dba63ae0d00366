"""The ``hand-metrics`` command line: ``main()`` in process (exit codes, outputs), and the installed console script
in a shell pipe (stdin)."""

import json

import numpy as np
import pytest
import zarr
from tests.conftest import invoke, shell

from advdex_common.predictions import write_predictions
from hand_metrics.cli import main


@pytest.fixture
def npz(tmp_path):
    rng = np.random.default_rng(0)
    gt = rng.normal(scale=0.05, size=(8, 4, 21, 3))
    path = tmp_path / "ours.npz"
    objects = rng.normal(scale=0.05, size=(8, 50, 3))
    tasks = np.array(["a", "b"] * 4)
    np.savez(
        path, pred=gt + [0.01, 0.0, 0.0], gt=gt, object_points=objects, state_keypoints=gt[:, 0], sample_task=tasks
    )
    return path


def test_json_summary_of_a_keypoint_file(npz):
    result = invoke(main, npz, "--json", "--bootstrap", "100", "--quiet")
    assert result.code == 0, result.stderr
    s = json.loads(result.stdout)
    keys = "d_ho_mm d_ho_init_mm mpjpe_mm mpjpe_ra_mm pa_mpjpe_mm mwte_mm auc_0_50 auc_0_50_pa n_samples n_invalid"
    assert set(keys.split()) | {"ci95", "per_finger", "per_step"} <= set(s)
    assert s["mpjpe_mm"] == pytest.approx(10.0) and s["mwte_mm"] == pytest.approx(10.0)
    assert s["n_samples"] == 8 and s["name"] == "ours" and len(s["per_step"]) == 4
    assert set(s["per_task"]) == {"a", "b"} and result.stderr == ""


def test_report_markdown_and_plot_files(npz, tmp_path):
    outputs = ("--markdown", tmp_path / "t.md", "--plot", tmp_path / "c.png")
    code, out, err = invoke(main, npz, "--bootstrap", "50", *outputs)
    assert code == 0, err
    report = tmp_path / "ours.metrics.json"
    assert out.strip() == str(report)
    assert json.loads(report.read_text())["mpjpe_mm"] == pytest.approx(10.0)
    assert "| ours | " in (tmp_path / "t.md").read_text()
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"
    assert "MPJPE" in err  # the table
    code, _, err = invoke(main, npz, "--bootstrap", "0")
    assert code == 2 and err.startswith("error: ") and "--overwrite" in err
    assert invoke(main, npz, "--bootstrap", "0", "--overwrite", "--out", tmp_path / "o.json").code == 0
    assert json.loads((tmp_path / "o.json").read_text())["name"] == "ours"


def test_the_hold_still_baseline_in_the_json_and_the_tables(npz, tmp_path):
    code, out, err = invoke(main, npz, "--json", "--bootstrap", "0", "--markdown", tmp_path / "t.md")
    assert code == 0, err
    s = json.loads(out)
    assert s["baseline"]["name"] == "hold_still" and set(s["ratio_to_baseline"]) == set(s["baseline"]) - {"name"}
    held = s["baseline"]["mpjpe_mm"]
    assert s["ratio_to_baseline"]["mpjpe_mm"] == pytest.approx(10.0 / held, abs=1e-6)
    assert "hold still" in err and "ratio" in err
    assert f"| ours | MPJPE ↓ | 10.0 | {held:.1f} | {10.0 / held:.2f} |" in (tmp_path / "t.md").read_text()

    bare = tmp_path / "bare.npz"
    np.savez(bare, pred=np.zeros((2, 3, 21, 3)), gt=np.zeros((2, 3, 21, 3)))
    code, out, err = invoke(main, bare, "--json", "--bootstrap", "0")
    assert code == 0 and json.loads(out)["baseline"] is None and "hold still" not in err
    notes = [line for line in err.splitlines() if "baseline" in line]
    assert notes == ["warning: bare: baseline is null: no state in the input (a keypoint file without state_keypoints)"]


def test_several_inputs_with_names_and_a_store_from_stdin(npz, tmp_path):
    rng = np.random.default_rng(1)
    gt = np.zeros((5, 3, 108), np.float32)
    gt[..., [3, 7, 57, 61]] = 1.0  # identity wrist rotations of both hands
    gt[..., 9:54] = rng.normal(scale=0.2, size=(5, 3, 45))
    mask = np.zeros((5, 3, 108), bool)
    mask[..., :54] = True  # right hand only
    store = write_predictions(
        tmp_path / "base.zarr",
        pred=gt + np.float32(0.02) * (np.arange(108) == 1),  # right wrist 20 mm along y
        gt=gt,
        mask=mask,
        state=gt[:, 0],
        sample_episode=np.arange(5),
        sample_frame=np.zeros(5, int),
        object_points=rng.normal(scale=0.05, size=(5, 30, 3)),
        source_store="s.zarr",
        checkpoint="c",
    )
    command = f"echo {store} | hand-metrics - --json --bootstrap 20 --names baseline,ours --keypoints {npz}"
    result = shell(command, tmp_path)
    assert result.returncode == 0, result.stderr
    base, ours = json.loads(result.stdout)
    assert (base["name"], ours["name"]) == ("baseline", "ours")
    assert base["mwte_mm"] == pytest.approx(20.0, abs=1e-3) and base["d_ho_mm"] is not None
    assert base["excluded_by_reason"]["hand_absent"] == 5 * 3 * 21


def test_bad_input_exits_2_with_one_line(tmp_path, npz):
    bad = tmp_path / "bad.npz"
    np.savez(bad, pred=np.zeros((2, 3, 21, 3)), gt=np.zeros((2, 4, 21, 3)))
    mm = tmp_path / "mm.npz"
    np.savez(mm, pred=np.full((2, 3, 21, 3), 120.0), gt=np.full((2, 3, 21, 3), 120.0))
    jaas = np.zeros((2, 3, 108), np.float32)
    future = write_predictions(
        tmp_path / "v2.zarr",
        pred=jaas,
        gt=jaas,
        mask=jaas > 0,
        state=jaas[:, 0],
        sample_episode=np.arange(2),
        sample_frame=np.arange(2),
        source_store="s",
        checkpoint="c",
    )
    zarr.open_group(future, mode="r+").attrs["jaas_version"] = 2
    cases = [
        ((future,), "JAAS version 2 is unknown"),
        ((bad,), "horizons (H) disagree"),
        ((mm,), "expected metres"),
        ((tmp_path / "no.zarr",), "no such prediction store"),
        ((npz, npz, "--names", "one"), "--names gives 1 name(s) for 2 input(s)"),
        ((npz, "--bootstrap", "-1"), "--bootstrap"),
    ]
    for args, message in cases:
        code, out, err = invoke(main, *args, "--json")
        lines = err.strip().splitlines()
        assert (code, out) == (2, "") and len(lines) == 1, err
        assert lines[0].startswith("error: ") and message in lines[0]


def test_missing_object_points_give_null_d_ho_and_exit_0(tmp_path):
    path = tmp_path / "k.npz"
    np.savez(path, pred=np.zeros((2, 3, 21, 3)), gt=np.zeros((2, 3, 21, 3)))
    code, out, err = invoke(main, path, "--json", "--bootstrap", "0")
    assert code == 0
    s = json.loads(out)
    assert s["d_ho_mm"] is None and "object point cloud" in s["null_reasons"]["d_ho_mm"]
    assert "d_ho_mm is null" in err and s["mpjpe_mm"] == 0.0


def test_non_finite_predictions_exit_1_after_the_summary(tmp_path):
    path = tmp_path / "k.npz"
    pred = np.zeros((3, 2, 21, 3))
    pred[1, 0, 5, 1] = np.nan
    np.savez(path, pred=pred, gt=np.zeros((3, 2, 21, 3)))
    result = invoke(main, path, "--json", "--bootstrap", "0", "--quiet")
    assert result.code == 1 and json.loads(result.stdout)["n_invalid"] == 1
    assert result.stderr.startswith("error: 1 prediction(s) contain NaN")


def test_allow_invalid_exits_0(tmp_path):
    path = tmp_path / "k.npz"
    np.savez(path, pred=np.full((3, 2, 21, 3), np.inf), gt=np.zeros((3, 2, 21, 3)))
    code, out, _ = invoke(main, path, "--json", "--bootstrap", "0", "--allow-invalid")
    assert code == 0 and json.loads(out)["n_invalid"] == 3
