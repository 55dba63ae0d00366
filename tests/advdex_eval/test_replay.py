"""advdex-eval replay, as the README pipes it: a demonstration's recorded commands, played back from its own
initial state, succeed again; a store without simulated origins is refused with one line."""

from __future__ import annotations

import json

from tests.conftest import invoke, shell

from advdex_eval.cli import main
from jaas_map.cli import main as jaas_map


def test_a_demo_s_commands_replay_to_success(tmp_path):
    result = shell(
        "advdex-eval demos --embodiment dexh13 --task press_button -n 1 --image-size 16 --out d --quiet "
        "| jaas-map --from dexh13 --out s.zarr --quiet | advdex-eval replay --json --quiet",
        tmp_path,
        check=True,
    )
    summary = json.loads(result.stdout)
    assert summary["overall"]["n_trials"] == 1 and summary["overall"]["n_success"] == 1
    assert summary["settings"]["grasp_margin"] == 0.0  # recorded commands: no margin by default


def test_a_store_without_simulated_origins_is_refused(tmp_path):
    examples = invoke(jaas_map, "example", "dexh13", "--out", tmp_path / "ex", "-n", "1", "--frames", "8").stdout
    assert invoke(jaas_map, "--from", "dexh13", "--out", tmp_path / "s.zarr", stdin=examples).code == 0
    result = invoke(main, "replay", tmp_path / "s.zarr")
    assert result.one_line_error
    assert "no episode records a simulated initial state" in result.stderr and "Traceback" not in result.stderr


def test_a_human_demo_replays_on_the_dexh13_through_its_fingertips_from_the_cli(tmp_path):
    """The documented pipe with --finger-map fingertips: the replay records the map and counts the frames the hand
    could not reach. Whether the object is lifted is not asserted: since the wrist's force limit (issue 28) none
    of the first six seed-0 human grasp_single demos is (docs/embodiments.md, "One meaning of JAAS")."""
    result = shell(
        "advdex-eval demos --embodiment mano --task grasp_single -n 1 --image-size 16 --out d --quiet > /dev/null && "
        "jaas-map --from mano d/grasp_single-0000.npz --out s.zarr --quiet "
        "| advdex-eval replay --embodiment dexh13 --finger-map fingertips --out r --json --quiet",
        tmp_path,
        check=True,
    )
    summary = json.loads(result.stdout)
    assert summary["settings"]["finger_map"] == "fingertips" and summary["overall"]["n_trials"] == 1
    records = [json.loads(line) for line in (tmp_path / "r" / "trials.jsonl").read_text().splitlines()]
    assert records[0]["status"] in ("success", "failure") and records[0]["unreachable_frames"] >= 0
