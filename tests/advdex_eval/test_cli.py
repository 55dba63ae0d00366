"""advdex-eval's command line: a shell-level run on the real environment (results, video, Markdown, JSON), its
shards run apart in this process and merged = the whole run (same seed = same trials across processes), bad
input as one line with exit 2, and checkpoints that do not load."""

from __future__ import annotations

import hashlib
import json

import pytest
from tests.conftest import invoke, shell

from advdex_eval.cli import main

QUICK = "--policy random --tasks push_cube --trials 2 --image-size 32 --time-limit 1"
TIMING = ("wall_s", "video")


def lines(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def without(record: dict, keys) -> dict:
    return {k: v for k, v in record.items() if k not in keys}


def test_trials_video_markdown_then_shards_merged_and_in_process_equal_the_whole_run(tmp_path):
    command = f"advdex-eval trials {QUICK} --video 1 --video-size 64 --markdown r.md --out r"
    result = shell(command, tmp_path, check=True)
    assert result.stdout == "r/summary.json\n"
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["policy"] == "random" and summary["seed"] == 0 and summary["complete"]
    task = summary["tasks"]["push_cube"]
    assert (
        task["n_trials"] == 2
        and task["success_rate"] == 0.0
        and task["ci95"] == pytest.approx([0.0, 0.65762], abs=1e-5)
    )
    records = lines(tmp_path / "r" / "trials.jsonl")
    assert [(r["task"], r["trial"], r["region"], r["status"]) for r in records] == [
        ("push_cube", k, 0, "failure") for k in range(2)
    ]
    assert (
        records[0]["steps"] == 10
        and records[0]["time"] == pytest.approx(1.0)
        and "cm from the target" in records[0]["reason"]
    )
    assert records[0]["video"] == "videos/push_cube-00-r0.mp4" and "video" not in records[1]
    import imageio.v3 as iio

    video = iio.imread(tmp_path / "r" / records[0]["video"])
    assert video.shape == (11, 64, 64, 3) and video.std() > 5  # the reset and 10 control steps, not blank
    assert "| push_cube | 0/2 | 0.0% | [0.0%, 65.8%] | 0 |" in (tmp_path / "r.md").read_text()

    shards = [tmp_path / f"s{i}" for i in range(2)]  # in this process: the same trials as the shell's process
    for i, out in enumerate(shards):
        assert invoke(main, "trials", *QUICK.split(), "--shard", f"{i}/2", "--out", out, "--quiet").code == 0
    listed = "".join(f"{shard}\n" for shard in shards)  # what `ls -d s0 s1 | advdex-eval merge` reads
    result = invoke(main, "merge", "--out", tmp_path / "m", "--json", "--quiet", stdin=listed)
    assert result.code == 0, result.stderr
    merged = json.loads(result.stdout)
    drop = ("shard", "merged_from", "wall_s")
    assert without(merged, drop) == without(summary, drop)
    assert [without(r, TIMING) for r in lines(tmp_path / "m" / "trials.jsonl")] == [without(r, TIMING) for r in records]

    # --workers 0: the same trials in this process, no worker started
    assert invoke(main, "trials", *QUICK.split(), "--workers", "0", "--out", tmp_path / "w0", "--quiet").code == 0
    assert [without(r, TIMING) for r in lines(tmp_path / "w0" / "trials.jsonl")] == [
        without(r, TIMING) for r in records
    ]


def test_bad_names_and_values_are_one_line_listing_the_valid_ones(tmp_path):
    cases = [
        (["--tasks", "push_cube,fly"], "unknown task 'fly' in --tasks; expected task names (grasp_single, "),
        (["--tasks", "fly"], "or a group (seen, human, all)"),
        (["--embodiment", "robot"], "unknown embodiment 'robot'; expected one of dexh13, mano, gripper"),
        (["--variant", "dark"], "unknown variant 'dark'; expected one of default, unseen_objects"),
        (
            ["--policy", "smart"],
            "unknown policy 'smart' (no such name or checkpoint directory); expected hold, random, "
            "replay:STORE, scripted, a checkpoint directory, - (a checkpoint directory on stdin)",
        ),
        (["--trials", "21"], "--trials must be in 1..20"),
        (["--shard", "2/2"], "--shard 2/2: expected 0 <= I < N"),
        (["--control-hz", "15"], "--control-hz 15: physics runs at 500 Hz, so the control rate must divide it"),
        (["--variant", "unseen_objects", "--tasks", "push_cube"], "task 'push_cube' has no variant 'unseen_objects'"),
    ]
    for args, message in cases:
        policy = [] if "--policy" in args else ["--policy", "random"]
        code, out, err = invoke(main, "trials", *policy, *args, "--out", str(tmp_path / "x"))
        assert code == 2 and out == "", args
        assert err.count("\n") == 1 and err.startswith("error: ") and message in err, err
    code, _, err = invoke(main, "trials", "--policy", "-", stdin="a\nb\n")
    assert code == 2 and "expected one checkpoint directory on stdin, got 2 lines" in err
    (tmp_path / "done").mkdir()
    (tmp_path / "done" / "summary.json").write_text("{}")
    code, _, err = invoke(main, "trials", "--policy", "random", "--out", str(tmp_path / "done"))
    assert code == 2 and "summary.json exists; pass --overwrite to replace it" in err
    code, _, err = invoke(main, "merge", str(tmp_path / "done"), "--out", str(tmp_path / "m"))
    assert code == 2 and err.startswith("error: ") and "not a results directory of advdex-eval trials" in err


def _checkpoint(root, jaas_version: int):
    """A checkpoint directory whose manifest is right and whose config says ``jaas_version``."""
    root.mkdir()
    config = {"format": "advdex-checkpoint", "version": 1, "jaas_version": jaas_version, "policy": {}}
    files = {
        "config.json": json.dumps(config),
        "model.safetensors": "x",
        "stats.json": "{}",
        "domains.json": "[]",
        "metrics.jsonl": "",
    }
    manifest = {}
    for name, text in files.items():
        (root / name).write_text(text)
        manifest[name] = {"sha256": hashlib.sha256(text.encode()).hexdigest(), "bytes": len(text.encode())}
    (root / "MANIFEST.json").write_text(json.dumps({"format": "advdex-checkpoint", "version": 1, "files": manifest}))
    return root


def test_checkpoints_that_do_not_load_are_one_line(tmp_path):
    future = _checkpoint(tmp_path / "future", jaas_version=2)
    code, out, err = invoke(
        main,
        "trials",
        "--policy",
        "-",
        "--tasks",
        "push_cube",
        "--trials",
        "1",
        "--out",
        str(tmp_path / "r"),
        "--quiet",
        stdin=f"{future}\n",
    )
    assert code == 2 and out == "" and err == f"error: {future}: config.json has jaas_version 2, expected 1\n"
    (future / "stats.json").write_text('{"changed": true}')
    code, out, err = invoke(
        main,
        "trials",
        "--policy",
        str(future),
        "--tasks",
        "push_cube",
        "--trials",
        "1",
        "--out",
        str(tmp_path / "r"),
        "--quiet",
        "--overwrite",
    )
    assert (
        code == 2
        and err == f"error: {future}: stats.json does not match its sha256 in MANIFEST.json (changed after saving)\n"
    )
